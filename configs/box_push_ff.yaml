# box_push_ff: written by `secact design simon.yaml box_carry.yaml --scenario box_push.yaml` (regenerate, do not edit by hand).
#
# rules: primary = moved > 1 deg by the motion; F&F/eigen: every joint (the push scenario's rule: a joint at the hardware's gains cannot give under the push; the feedforward carries the motion) at the lowest gains that pass the stability check, then run: the gains of a joint whose command comes nearer a limit than min(5 deg, 10 % of range) or exceeds its velocity limit are doubled (all secondary joints' when the primary RMS exceeds 0.05 rad or the driver clamps), at most 4 times, until every requirement is met; weight: under a mass amplification a, a low-gain joint's gain is doubled until the weight the feedforward does not hold, (a - 1) |g(q)| along the motion, sags it by at most 0.05 rad;
# damping: the smallest ratio of 0.2/0.3/0.4/0.5/0.7/1 the check admits on each joint's mode (gravity stiffness included): low-gain joints 0.7 (smallest of 0.2/0.3/0.4/0.5/0.7/1 whose low-gain loop passes the check (0.2, 0.3, 0.4, 0.5 fail its margins)), passive joints 0.2 (no loop to reject it) on every mode of the coupled passive chain (each joint's own-mode damping scaled by the smallest factor that gives it); SIL passive = the free secondary joints (reached through the body, neither carrying nor riding on a primary joint), else the reached ones it carries, that hang at rest at the motion's first pose (their carried mass within 0.05 rad of hanging straight; under a push: any);
# amplification = the push scale (external_scale: the estimated push the technique applies) of 0.125/0.25/0.375/0.5/0.75/1/1.5/2/3/4/6/8 (the geometric ladder up to its safety ceiling, climbed up to the first factor that cannot be designed: loops failing the check, or primary, limits or clamps out of their bounds; bisected below it while the motion still grew, to within x1.25) with the largest secondary motion (most-moving joint, peak to peak from the push to 1 s after it)
# scenario box_push.yaml: fore/aft chest push during the box carry, the box held in simulation; the emulated robot starts at the motion's first pose; pushes box_torso_push.yaml; the technique reads difference_estimator's estimate one tick late
#
# feedforward sources at x0.125: nominal_id: torso_pitch 6.79 deg p-p; reduced: torso_pitch 6.79 deg p-p
# feedforward: nominal_id (largest secondary motion at x0.125)
# the push's scale (external_scale) ladder 0.125/0.25/0.375/0.5/0.75/1/1.5/2/3/4/6/8: stopped at x3, the first factor that cannot be designed: torso_pitch commanded 0.57 rad/s over its velocity limit; driver clamped 78 tick(s)
# the push's scale (external_scale): secondary motion per factor designed [deg p-p]: x0.125 6.79, x0.25 13.52, x0.375 9.14, x0.5 10.05, x0.75 9.44, x1 8.03, x1.5 11.96, x2 10.60; kept x0.25 (the largest)
# chosen: amplification x0.25; secondary gains the stability-lowest, raised on: right_wrist_x x2; stability check: PASS (2 loop(s)); tightest: loop 'technique.sim' joint torso_pitch at pose 24: gain margin 6.03 dB >= 6 dB (gain reduction: the loop is unstable without enough gain)
# at x0.125: primary RMS 0.0175 rad, clamps 0; secondary p-p [deg]: torso_pitch 6.81, right_wrist_x 2.49, left_wrist_x 2.40
# at x0.25: primary RMS 0.0231 rad, clamps 0; secondary p-p [deg]: torso_pitch 13.58, left_elbow_x 4.35, right_elbow_x 4.30
#
#   source --PRIMARY--> technique --TECH_COMMAND--> driver --ROBOT_COMMAND--> emulator --ROBOT_STATE--> driver
#   driver --MEASURED, ROBOT_COMMAND--> estimator --EST_EXTERNAL (delay 1)--> technique.external (x external_scale)
name: box_push_ff
duration: 6.0
clock: {mode: lockstep, rate_hz: 1000}
record: logs/box_push_ff.lcmlog
defaults: {robot: robots/simon.yaml, simulator: exudyn}
nodes:
  source:
    type: keyframes
    params: {path: motions/box_carry.yaml, missing: zero}
    outputs: {motion: PRIMARY}
  technique:
    type: ff
    params:
      virtual_objects:
      - name: box
        links: [left_hand, right_hand]
        mass: 0.5
        com: [0.0, 0.0, -0.08]
        closed_loop: {stiffness: 20000.0, damping: 100.0, frame: torso}
      feedforward: nominal_id
      external_scale: 0.25
      kp: {torso_yaw: 8.0, torso_pitch: 145.0, left_shoulder_x: 82.6, left_shoulder_y: 65.9, left_shoulder_z: 86.4,
        left_elbow_x: 54.2, left_forearm_z: 17.3, left_wrist_x: 8.64, left_wrist_y: 9.04, right_shoulder_x: 90.4,
        right_shoulder_y: 90.4, right_shoulder_z: 90.4, right_elbow_x: 54.2, right_forearm_z: 18.1, right_wrist_x: 18.1,
        right_wrist_y: 9.04}
      kd: {torso_yaw: 2.29, torso_pitch: 20.7, left_shoulder_x: 5.8, left_shoulder_y: 3.92, left_shoulder_z: 1.73,
        left_elbow_x: 1.9, left_forearm_z: 0.178, left_wrist_x: 0.259, left_wrist_y: 0.147, right_shoulder_x: 6.05,
        right_shoulder_y: 4.51, right_shoulder_z: 1.77, right_elbow_x: 1.9, right_forearm_z: 0.182, right_wrist_x: 0.372,
        right_wrist_y: 0.147}
      motion: motions/box_carry.yaml
      missing: zero
    inputs:
      motion: PRIMARY
      external: {channel: EST_EXTERNAL, delay: 1}
    outputs: {command: TECH_COMMAND, sim_state: TECH_SIM_STATE}
  driver:
    type: robot_driver
    inputs: {command: TECH_COMMAND, robot_state: ROBOT_STATE}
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
  estimator:
    type: difference_estimator
    params:
      contact_points:
        torso:
        - [0.125, 0.0, 0.4]
        - [-0.125, 0.0, 0.4]
    inputs: {state: MEASURED, command: ROBOT_COMMAND}
    outputs: {external: EST_EXTERNAL}
  log:
    type: npz_sink
    params: {path: logs/box_push_ff.npz}
    inputs: {motion: PRIMARY, state: ROBOT_STATE, command: TECH_COMMAND, external: EST_EXTERNAL}
