# The paper's fore/aft push on the chest during the box-moving motion (Figs. 4-6): the 800 N,
# 0.15 s half-sine of torso_fore_aft.yaml, 0.8 s into configs/motions/box_carry.yaml (lifting,
# box in the hands).
description: fore/aft chest push during the box carry
pushes:
  - name: chest_push
    link: torso
    point: [0.125, 0.0, 0.40]
    direction: [-1.0, 0.0, 0.0]
    force: 800.0
    start: 0.8
    duration: 0.15
    profile: half_sine
