# Fast right-arm tennis swing (paper, Sec. VI-A, Fig. 2a): the right arm swings back, then
# forward across the body and follows through; torso and the whole left arm are commanded to
# zero (arms hanging: q = 0 is a passive rest), so any left-arm motion is secondary.
# Sources using this file set `missing: zero` for the joints not listed (left arm, torso yaw).
# Peak right shoulder_x speed ~4 rad/s, acceleration ~20 rad/s^2.
units: deg
joints: [torso_pitch, right_shoulder_x, right_shoulder_y, right_shoulder_z, right_elbow_x, right_wrist_x]
times:  [0.0, 0.3, 0.9, 1.05, 1.65, 1.85, 2.6, 3.0]
frames:
  - [0,    0,   0,   0,   0,   0]   # rest
  - [0,    0,   0,   0,   0,   0]   # still
  - [0,  -35,  40,  30,  40,  20]   # backswing
  - [0,  -35,  40,  30,  40,  20]   # wind-up pause
  - [0,   70,  25, -35,  15, -10]   # fast forward swing (hit)
  - [0,   80,  15, -40,  30, -15]   # follow-through
  - [0,    0,   0,   0,   0,   0]   # back to rest
  - [0,    0,   0,   0,   0,   0]   # settle
