# box_push_sil: written by `secact design simon.yaml box_carry.yaml --scenario box_push.yaml` (regenerate, do not edit by hand).
#
# rules: primary = moved > 1 deg by the motion; F&F/eigen: every joint (the push scenario's rule: a joint at the hardware's gains cannot give under the push; the feedforward carries the motion) at the lowest gains that pass the stability check, then run: the gains of a joint whose command comes nearer a limit than min(5 deg, 10 % of range) or exceeds its velocity limit are doubled (all secondary joints' when the primary RMS exceeds 0.05 rad or the driver clamps), at most 4 times, until every requirement is met; weight: under a mass amplification a, a low-gain joint's gain is doubled until the weight the feedforward does not hold, (a - 1) |g(q)| along the motion, sags it by at most 0.05 rad;
# damping: the smallest ratio of 0.2/0.3/0.4/0.5/0.7/1 the check admits on each joint's mode (gravity stiffness included): low-gain joints 0.7 (smallest of 0.2/0.3/0.4/0.5/0.7/1 whose low-gain loop passes the check (0.2, 0.3, 0.4, 0.5 fail its margins)), passive joints 0.2 (no loop to reject it) on every mode of the coupled passive chain (each joint's own-mode damping scaled by the smallest factor that gives it); SIL passive = the free secondary joints (reached through the body, neither carrying nor riding on a primary joint), else the reached ones it carries, that hang at rest at the motion's first pose (their carried mass within 0.05 rad of hanging straight; under a push: any);
# amplification = the push scale (external_scale: the estimated push the technique applies) of 0.125/0.25/0.375/0.5/0.75/1/1.5/2/3/4/6/8 (the geometric ladder up to its safety ceiling, climbed up to the first factor that cannot be designed: loops failing the check, or primary, limits or clamps out of their bounds; bisected below it while the motion still grew, to within x1.25) with the largest secondary motion (most-moving joint, peak to peak from the push to 1 s after it)
# scenario box_push.yaml: fore/aft chest push during the box carry, the box held in simulation; the emulated robot starts at the motion's first pose; pushes box_torso_push.yaml; the technique reads difference_estimator's estimate one tick late
#
# SIL passive set: right_forearm_z kept actuated (hardware gains): passive, the check finds its mode unstable at x0.125 (loop 'technique.sim' joint right_forearm_z at pose 24: closed loop unstable: spectral radius 1.020651 > 1 (mode dominated by right_forearm_z; unstable at 50 of 50 poses))
# SIL passive set: left_forearm_z kept actuated (hardware gains): passive, the check finds its mode unstable at x0.125 (loop 'technique.sim' joint left_forearm_z at pose 24: closed loop unstable: spectral radius 1.020644 > 1 (mode dominated by left_forearm_z; unstable at 50 of 50 poses))
# SIL stops: left_wrist_x, right_wrist_x ran past a joint limit (the simulation had no stops); the passive joints get the robot's stops by the stop rule: inside the limits by 1.25 x each joint's limit margin (left_wrist_x 4.38 deg, left_wrist_y 6.25 deg, right_wrist_x 4.38 deg, right_wrist_y 6.25 deg), stiffness 27.6 N m/rad (the largest carried torque presses a stop a quarter margin in), damping 0.158 N m s/rad (ratio 0.2 on the joint's own mode)
# SIL passive chain's coupled modes (actuated joints held) [Hz, damping ratio]: 0.88 Hz 0.21, 0.88 Hz 0.21 (the rule: every mode at least 0.2)
# the push's scale (external_scale) ladder 0.125/0.25/0.375/0.5/0.75/1/1.5/2/3/4/6/8: stopped at x3, the first factor that cannot be designed: torso_pitch commanded 0.67 rad/s over its velocity limit; driver clamped 86 tick(s)
# bisected below it (the motion still grew): x2.4 fails (torso_pitch commanded 0.23 rad/s over its velocity limit; driver clamped 42 tick(s))
# the push's scale (external_scale): secondary motion per factor designed [deg p-p]: x0.125 3.34, x0.25 3.78, x0.375 4.24, x0.5 4.72, x0.75 5.73, x1 7.61, x1.5 7.63, x2 8.51; kept x2 (the largest)
# chosen: amplification x2; passive damping the stability-lowest, raised on: left_wrist_x x16, right_wrist_x x16; stability check: PASS (2 loop(s)); tightest: loop 'driver.hardware' joint right_shoulder_z at pose 3: gain margin 12.1 dB >= 6 dB
# at x0.125: primary RMS 0.0036 rad, clamps 0; secondary p-p [deg]: right_wrist_x 5.06, left_wrist_x 4.92, torso_pitch 3.34
# at x2: primary RMS 0.0079 rad, clamps 0; secondary p-p [deg]: torso_pitch 8.51, right_wrist_x 7.23, left_wrist_x 7.15
#
#   source --PRIMARY--> technique --TECH_COMMAND--> driver --ROBOT_COMMAND--> emulator --ROBOT_STATE--> driver
#   driver --MEASURED, ROBOT_COMMAND--> estimator --EST_EXTERNAL (delay 1)--> technique.external (x external_scale)
name: box_push_sil
duration: 6.0
clock: {mode: lockstep, rate_hz: 1000}
record: logs/box_push_sil.lcmlog
defaults: {robot: robots/simon.yaml, simulator: exudyn}
nodes:
  source:
    type: keyframes
    params: {path: motions/box_carry.yaml, missing: zero}
    outputs: {motion: PRIMARY}
  technique:
    type: sil
    params:
      virtual_objects:
      - name: box
        links: [left_hand, right_hand]
        mass: 0.5
        com: [0.0, 0.0, -0.08]
        closed_loop: {stiffness: 20000.0, damping: 100.0, frame: torso}
      passive: [left_wrist_x, left_wrist_y, right_wrist_x, right_wrist_y]
      external_scale: 2.0
      limit_stiffness: 442.0
      limit_damping: 0.632
      limit_inset: {left_wrist_x: 0.0764, left_wrist_y: 0.109, right_wrist_x: 0.0764, right_wrist_y: 0.109}
      passive_damping: {left_wrist_x: 0.286, left_wrist_y: 0.0156, right_wrist_x: 0.286, right_wrist_y: 0.0156}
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
    params: {path: logs/box_push_sil.npz}
    inputs: {motion: PRIMARY, state: ROBOT_STATE, command: TECH_COMMAND, external: EST_EXTERNAL}
