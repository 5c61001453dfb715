# Two scripted pushes for the estimator figures (bench/push_estimation.py): the paper's fore/aft
# chest push (800 N half-sine, 0.15 s: the torso servo saturates at its 300 N m limit) and a
# hand push on the left forearm from the front (60 N, 0.2 s), far enough apart that each
# estimate has decayed before the next push.
description: torso push then left-forearm push, for the estimation figures
pushes:
  - name: chest_push
    link: torso
    point: [0.125, 0.0, 0.40]
    direction: [-1.0, 0.0, 0.0]
    force: 800.0
    start: 0.3
    duration: 0.15
    profile: half_sine
  - name: forearm_push
    link: left_forearm
    point: [0.0, 0.0, -0.15]
    direction: [-1.0, 0.0, -0.3]
    force: 60.0
    start: 0.9
    duration: 0.2
    profile: half_sine
