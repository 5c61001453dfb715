# The box-moving motion of configs/motions/box_move.yaml from the moment the box is grasped
# (paper Sec. VI-B, Figs. 4-6): grasp pose (wrists near -40 deg), lift, carry 30 deg to the
# left, put down. It starts at the grasp so that SIL's passive elbows and wrists start where the
# box is held (a passive joint does not follow a primary motion that moves it there), and the
# box-push graphs and their tests start with the box in the hands.
# The box is rigid: the hands stay the box's width apart (58.7 cm at the grasp points the report
# measures). Flexing the elbows with the upper arms abducted brings the hands together, so the
# lifted frames abduct a little more (shoulder_y 11.6 deg instead of 10): without that the
# primary motion itself squeezed the box by 3 cm, and a simulation that holds the box (SIL's
# closed loop) showed that as a "drop" against the primary.
units: deg
joints: [torso_yaw, torso_pitch,
         left_shoulder_x, left_shoulder_y, left_elbow_x, left_wrist_x,
         right_shoulder_x, right_shoulder_y, right_elbow_x, right_wrist_x]
times: [0.0, 0.5, 2.0, 3.5, 5.5]
frames:
  - [  0,  5,  35, 10,  60, -38,  35, 10,  60, -38]   # grasp (box in the hands)
  - [  0,  5,  35, 10,  60, -38,  35, 10,  60, -38]   # hold
  - [  0,  0,  45, 11.6, 75, -38,  45, 11.6, 75, -38]   # lift
  - [ 30,  0,  45, 11.6, 75, -38,  45, 11.6, 75, -38]   # carry to the left
  - [ 30,  5,  35, 10,  60, -38,  35, 10,  60, -38]   # put down
