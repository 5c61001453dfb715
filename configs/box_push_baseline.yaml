# box_push_baseline: written by `secact design simon.yaml box_carry.yaml --scenario box_push.yaml` -- no technique: the stiff hardware servo tracks the primary motion.
#
#   source --PRIMARY--> driver --ROBOT_COMMAND--> emulator --ROBOT_STATE--> driver
#   (box_push.yaml: fore/aft chest push during the box carry, the box held in simulation)
name: box_push_baseline
duration: 6.0
clock: {mode: lockstep, rate_hz: 1000}
record: logs/box_push_baseline.lcmlog
defaults: {robot: robots/simon.yaml, simulator: exudyn}
nodes:
  source:
    type: keyframes
    params: {path: motions/box_carry.yaml, missing: zero}
    outputs: {motion: PRIMARY}
  driver:
    type: robot_driver
    inputs: {motion: PRIMARY, robot_state: ROBOT_STATE}
    outputs: {robot_command: ROBOT_COMMAND, state: MEASURED}
  emulator:
    type: robot_emulator
    inputs:
      command: {channel: ROBOT_COMMAND, delay: 1}
    outputs: {state: ROBOT_STATE, truth: ROBOT_PUSH_TRUTH}
    params:
      initial_pose: {torso_pitch: 0.087266, left_shoulder_x: 0.610865, left_shoulder_y: 0.174533, left_elbow_x: 1.047198,
        left_wrist_x: -0.663225, right_shoulder_x: 0.610865, right_shoulder_y: 0.174533, right_elbow_x: 1.047198,
        right_wrist_x: -0.663225}
      pushes_file: pushes/box_torso_push.yaml
      seed: 5
  log:
    type: npz_sink
    params: {path: logs/box_push_baseline.npz}
    inputs: {motion: PRIMARY, state: ROBOT_STATE}
