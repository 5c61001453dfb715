# Slow box-moving pick-and-place (paper, Sec. VI-B): both arms reach forward, wrists held near
# their -40 deg limit to clutch the box, lift, carry it 30 deg to the left with the torso, put it
# down, return. Velocities and accelerations are kept low so that internal forces produce little
# secondary motion; the pushes (configs/pushes) supply the external force.
units: deg
joints: [torso_yaw, torso_pitch,
         left_shoulder_x, left_shoulder_y, left_elbow_x, left_wrist_x,
         right_shoulder_x, right_shoulder_y, right_elbow_x, right_wrist_x]
times: [0.0, 2.0, 3.5, 5.0, 7.0, 8.5, 10.0, 12.0]
frames:
  - [  0,  0,   0,  0,   0,   0,   0,  0,   0,   0]   # rest
  - [  0,  5,  35, 10,  60, -38,  35, 10,  60, -38]   # reach, grasp (wrists near -40 deg)
  - [  0,  0,  45, 10,  75, -38,  45, 10,  75, -38]   # lift
  - [ 30,  0,  45, 10,  75, -38,  45, 10,  75, -38]   # carry to the left
  - [ 30,  5,  35, 10,  60, -38,  35, 10,  60, -38]   # put down
  - [ 30,  0,  20,  5,  40, -20,  20,  5,  40, -20]   # release
  - [  0,  0,   0,  0,   0,   0,   0,  0,   0,   0]   # return
  - [  0,  0,   0,  0,   0,   0,   0,  0,   0,   0]   # settle
