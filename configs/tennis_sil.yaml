# tennis_sil: written by `secact design simon.yaml tennis_swing.yaml` (regenerate, do not edit by hand).
#
# rules: primary = moved > 1 deg by the motion; F&F/eigen: primary joints at the hardware gains, secondary joints at the lowest gains (those the motion does not reach, or holds within their limit margin, at the hardware gains: left_shoulder_y, left_wrist_y) that pass the stability check, then run: the gains of a joint whose command comes nearer a limit than min(5 deg, 10 % of range) or exceeds its velocity limit are doubled (all secondary joints' when the primary RMS exceeds 0.05 rad or the driver clamps), at most 4 times, until every requirement is met; weight: under a mass amplification a, a low-gain joint's gain is doubled until the weight the feedforward does not hold, (a - 1) |g(q)| along the motion, sags it by at most 0.05 rad;
# damping: the smallest ratio of 0.2/0.3/0.4/0.5/0.7/1 the check admits on each joint's mode (gravity stiffness included): low-gain joints 0.5 (smallest of 0.2/0.3/0.4/0.5/0.7/1 whose low-gain loop passes the check (0.2, 0.3, 0.4 fail its margins)), passive joints 0.2 (no loop to reject it) on every mode of the coupled passive chain (each joint's own-mode damping scaled by the smallest factor that gives it); SIL passive = the free secondary joints (reached through the body, neither carrying nor riding on a primary joint), else the reached ones it carries, that hang at rest at the motion's first pose (their carried mass within 0.05 rad of hanging straight; under a push: any);
# amplification = the mass/inertia factor of 1/2/3/4/6/8/12/16/24/32/48/64 (the geometric ladder up to its safety ceiling, climbed up to the first factor that cannot be designed: loops failing the check, or primary, limits or clamps out of their bounds; bisected below it while the motion still grew, to within x1.25) with the largest secondary motion (most-moving free DOF, peak to peak)
#
# SIL passive chain's coupled modes (actuated joints held) [Hz, damping ratio]: 0.66 Hz 0.20, 0.69 Hz 0.47, 0.93 Hz 0.58, 0.95 Hz 0.69 (the rule: every mode at least 0.2)
# amplification ladder 1/2/3/4/6/8/12/16/24/32/48/64: stopped at x12, the first factor that cannot be designed: stability check: FAIL (1 failure(s) in 1 of 2 loop(s)); worst: loop 'technique.sim' joint torso_yaw at pose 11: phase margin 23.6 deg < 30 deg
# bisected below it (the motion still grew): x9.8 fails (stability check: FAIL (1 failure(s) in 1 of 2 loop(s)); worst: loop 'technique.sim' joint torso_yaw at pose 11: phase margin 28.4 deg < 30 deg)
# amplification: secondary motion per factor designed [deg p-p]: x1 0.16, x2 0.33, x3 0.48, x4 0.63, x6 0.97, x8 1.27; kept x8 (the largest)
# chosen: amplification x8; passive damping the stability-lowest, raised on: none; stability check: PASS (2 loop(s)); tightest: loop 'technique.sim' joint torso_yaw at pose 10: phase margin 34 deg >= 30 deg
# at x1: primary RMS 0.0028 rad, clamps 0; secondary p-p [deg]: left_wrist_x 0.16, left_shoulder_x 0.15, left_elbow_x 0.12
# at x8: primary RMS 0.0075 rad, clamps 0; secondary p-p [deg]: left_shoulder_x 1.27, left_elbow_x 1.07, left_wrist_x 0.97
#
#   source --PRIMARY--> technique --TECH_COMMAND--> driver --ROBOT_COMMAND--> emulator --ROBOT_STATE--> driver
name: tennis_sil
duration: 4.198
clock: {mode: lockstep, rate_hz: 1000}
record: logs/tennis_sil.lcmlog
defaults: {robot: robots/simon.yaml, simulator: exudyn}
nodes:
  source:
    type: keyframes
    params: {path: motions/tennis_swing.yaml, missing: zero}
    outputs: {motion: PRIMARY}
  technique:
    type: sil
    params:
      passive: [left_shoulder_x, left_shoulder_y, left_shoulder_z, left_elbow_x, left_forearm_z, left_wrist_x,
        left_wrist_y]
      mass_scale: 8.0
      inertia_scale: 8.0
      passive_damping: {left_shoulder_x: 18.3, left_shoulder_y: 26.0, left_shoulder_z: 0.448, left_elbow_x: 3.53,
        left_forearm_z: 0.16, left_wrist_x: 0.59, left_wrist_y: 0.536}
      motion: motions/tennis_swing.yaml
      missing: zero
    inputs: {motion: PRIMARY}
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
  log:
    type: npz_sink
    params: {path: logs/tennis_sil.npz}
    inputs: {motion: PRIMARY, state: ROBOT_STATE, command: TECH_COMMAND}
