# arm7_gripper: from its ready pose (away from zero) the arm swings its base, shoulder and
# elbow out and back; the wrist and the gripper (open 2 cm) hold.
joints: [joint1, joint2, joint3, joint4, joint5, joint6, joint7, finger_joint1]
times: [0.0, 0.64, 1.92, 3.2, 4.48, 5.6]
frames:
  - [0.0, -0.785, 0.0, -2.356, 0.0, 1.571, 0.785, 0.02]
  - [0.0, -0.785, 0.0, -2.356, 0.0, 1.571, 0.785, 0.02]
  - [1.2, -0.3,   0.0, -1.8,   0.0, 1.571, 0.785, 0.02]
  - [-0.6,-0.9,   0.0, -2.5,   0.0, 1.571, 0.785, 0.02]
  - [0.0, -0.785, 0.0, -2.356, 0.0, 1.571, 0.785, 0.02]
  - [0.0, -0.785, 0.0, -2.356, 0.0, 1.571, 0.785, 0.02]
