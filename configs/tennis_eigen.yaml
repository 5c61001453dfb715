# tennis_eigen: written by `secact design simon.yaml tennis_swing.yaml` (regenerate, do not edit by hand).
#
# rules: primary = moved > 1 deg by the motion; F&F/eigen: primary joints at the hardware gains, secondary joints at the lowest gains (those the motion does not reach, or holds within their limit margin, at the hardware gains: left_shoulder_y, left_wrist_y) that pass the stability check, then run: the gains of a joint whose command comes nearer a limit than min(5 deg, 10 % of range) or exceeds its velocity limit are doubled (all secondary joints' when the primary RMS exceeds 0.05 rad or the driver clamps), at most 4 times, until every requirement is met; weight: under a mass amplification a, a low-gain joint's gain is doubled until the weight the feedforward does not hold, (a - 1) |g(q)| along the motion, sags it by at most 0.05 rad;
# damping: the smallest ratio of 0.2/0.3/0.4/0.5/0.7/1 the check admits on each joint's mode (gravity stiffness included): low-gain joints 0.5 (smallest of 0.2/0.3/0.4/0.5/0.7/1 whose low-gain loop passes the check (0.2, 0.3, 0.4 fail its margins)), passive joints 0.2 (no loop to reject it) on every mode of the coupled passive chain (each joint's own-mode damping scaled by the smallest factor that gives it); SIL passive = the free secondary joints (reached through the body, neither carrying nor riding on a primary joint), else the reached ones it carries, that hang at rest at the motion's first pose (their carried mass within 0.05 rad of hanging straight; under a push: any);
# amplification = the mass/inertia factor of 1/2/3/4/6/8/12/16/24/32/48/64 (the geometric ladder up to its safety ceiling, climbed up to the first factor that cannot be designed: loops failing the check, or primary, limits or clamps out of their bounds; bisected below it while the motion still grew, to within x1.25) with the largest secondary motion (most-moving free DOF, peak to peak)
#
# eigen split: the largest gap of the eigenvalues (paper: the mostly-actuated eigenvectors; 1), or the fewest more that meet every requirement: 1 of 16 (81.3 % of the torque variance kept); ramp-in over the motion's initial rest 0.161 s
# amplification ladder 1/2/3/4/6/8/12/16/24/32/48/64: stopped at x16, the first factor that cannot be designed: no secondary gains pass the stability check (no uniform fraction of the declared gains in [0.001, 1] passes; worst: loop 'technique.sim' joint torso_pitch at pose 27: phase margin 12 deg < 30 deg)
# amplification: secondary motion per factor designed [deg p-p]: x1 6.09, x2 11.04, x3 7.91, x4 6.62, x6 8.37, x8 9.65, x12 9.79; kept x2 (the largest)
# chosen: amplification x2; secondary gains the stability-lowest, raised on: right_forearm_z x4, right_wrist_y x16; stability check: PASS (2 loop(s)); tightest: loop 'technique.sim' joint torso_pitch at pose 27: gain margin 6.22 dB >= 6 dB (gain reduction: the loop is unstable without enough gain)
# at x1: primary RMS 0.0024 rad, clamps 0; secondary p-p [deg]: left_wrist_x 6.09, left_elbow_x 3.32, left_shoulder_x 1.34
# at x2: primary RMS 0.0028 rad, clamps 0; secondary p-p [deg]: left_shoulder_x 11.04, left_elbow_x 5.26, left_wrist_x 4.89
#
#   source --PRIMARY--> technique --TECH_COMMAND--> driver --ROBOT_COMMAND--> emulator --ROBOT_STATE--> driver
name: tennis_eigen
duration: 4.198
clock: {mode: lockstep, rate_hz: 1000}
record: logs/tennis_eigen.lcmlog
defaults: {robot: robots/simon.yaml, simulator: exudyn}
nodes:
  source:
    type: keyframes
    params: {path: motions/tennis_swing.yaml, missing: zero}
    outputs: {motion: PRIMARY}
  technique:
    type: eigen
    params:
      split: count
      keep: 1
      start: ramp
      ramp_s: 0.161
      mass_scale: 2.0
      inertia_scale: 2.0
      kp: {torso_yaw: 8.0, torso_pitch: 314.0, left_shoulder_x: 5.0, left_shoulder_y: 5000.0, left_shoulder_z: 5.0,
        left_elbow_x: 3.0, left_forearm_z: 1.0, left_wrist_x: 0.5, left_wrist_y: 500.0, right_shoulder_x: 5000.0,
        right_shoulder_y: 5000.0, right_shoulder_z: 5000.0, right_elbow_x: 3000.0, right_forearm_z: 4.0,
        right_wrist_x: 500.0, right_wrist_y: 8.48}
      kd: {torso_yaw: 3.09, torso_pitch: 33.9, left_shoulder_x: 3.07, left_shoulder_y: 120.0, left_shoulder_z: 0.198,
        left_elbow_x: 0.586, left_forearm_z: 0.0529, left_wrist_x: 0.0954, left_wrist_y: 7.0, right_shoulder_x: 120.0,
        right_shoulder_y: 120.0, right_shoulder_z: 120.0, right_elbow_x: 40.0, right_forearm_z: 0.115,
        right_wrist_x: 7.0, right_wrist_y: 0.244}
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
    params: {path: logs/tennis_eigen.npz}
    inputs: {motion: PRIMARY, state: ROBOT_STATE, command: TECH_COMMAND}
