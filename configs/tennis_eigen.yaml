# Tennis swing (paper Sec. VI-A, Table I) -- eigenphysics: ID torques of the swing projected onto the mostly-actuated
# eigenvectors (largest linear gap), PD at 0.5 % of the hardware Kp (torso pitch 2 %).
#
#   keyframes --PRIMARY--> technique --TECH_COMMAND--> driver --SIMON_COMMAND--> emulator --SIMON_STATE--> driver
#
# Table I and plots: python bench/tennis_table.py (reads logs/tennis_eigen.npz).
name: tennis_eigen
duration: 3.5
clock: {mode: lockstep, rate_hz: 1000}
record: logs/tennis_eigen.lcmlog
defaults:
  robot: robots/simon.yaml
  simulator: exudyn
nodes:
  source:
    type: keyframes
    params: {path: motions/tennis_swing.yaml, missing: zero}
    outputs: {motion: PRIMARY}
  technique:
    type: eigen
    params:
      motion: motions/tennis_swing.yaml
      missing: zero
      split: gap
      gain_fraction: 0.005
      gain_overrides: {torso_pitch: 0.02}
    inputs: {motion: PRIMARY}
    outputs: {command: TECH_COMMAND, sim_state: TECH_SIM_STATE}
  driver:
    type: simon_driver
    inputs:
      command: TECH_COMMAND
      robot_state: SIMON_STATE
    outputs:
      robot_command: SIMON_COMMAND
      state: MEASURED
  emulator:
    type: simon_emulator
    inputs:
      command: {channel: SIMON_COMMAND, delay: 1}
    outputs:
      state: SIMON_STATE
      truth: SIMON_PUSH_TRUTH
  log:
    type: npz_sink
    params: {path: logs/tennis_eigen.npz}
    inputs: {motion: PRIMARY, state: SIMON_STATE, command: TECH_COMMAND}
