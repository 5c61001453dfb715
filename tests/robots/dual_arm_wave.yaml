# Keyframes for the dual-arm test robot: the right arm lifts forward and waves (the primary
# motion); the left arm, the wrists and grippers hold (where secondary motion can show). The
# grippers stay at 1 cm: a gripper the motion moves is primary (1 mm for a prismatic joint), and
# the wrist that carries it then supports it.
joints: [right_shoulder_pitch, right_shoulder_roll, right_elbow, right_wrist_pitch, left_gripper, right_gripper]
units: rad
times:  [0.0, 0.6, 1.1, 1.6, 2.1, 2.6, 3.2]
frames:
  - [0.0,  0.0,  0.0,  0.0, 0.01, 0.01]
  - [-0.9, -0.2, -0.8, 0.2, 0.01, 0.01]
  - [-1.3, -0.4, -1.2, 0.5, 0.01, 0.01]
  - [-1.3, -0.2, -0.6, -0.3, 0.01, 0.01]
  - [-1.3, -0.4, -1.2, 0.5, 0.01, 0.01]
  - [-0.7, -0.2, -0.6, 0.2, 0.01, 0.01]
  - [0.0,  0.0,  0.0,  0.0, 0.01, 0.01]
