# A hand push on SIMON's chest from the front, fore/aft (backwards, -x world), as in the
# paper's Fig. 4 baseline. 800 N peak half-sine over 0.15 s (impulse 76 N s) at the front of the
# chest at shoulder-blade height: the torso pitch deflects a few degrees against the hardware's
# stiff servo (its torque saturates at the 300 N m effort limit) and settles within about one
# oscillation. Used by configs/hold_push.yaml.
description: fore/aft push on the torso, from the front
pushes:
  - name: chest_push
    link: torso
    point: [0.125, 0.0, 0.40]   # torso link frame, m: front surface of the chest
    direction: [-1.0, 0.0, 0.0] # world frame: pushes the torso backwards
    force: 800.0                # N, peak
    start: 0.5                  # s
    duration: 0.15              # s
    profile: half_sine
