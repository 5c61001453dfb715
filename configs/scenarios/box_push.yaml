# The paper's box push (Sec. VI-B, Figs. 4-6) as a design scenario: a fore/aft chest push on the
# emulated SIMON while it carries a box, the push estimated from the hardware-vs-simulation
# difference and applied, scaled, in the technique's simulation.
#
#   secact design configs/robots/simon.yaml configs/motions/box_carry.yaml \
#       --scenario configs/scenarios/box_push.yaml --name box_push -o configs
description: fore/aft chest push during the box carry, the box held in simulation
pushes_file: ../pushes/box_torso_push.yaml
seed: 5
estimator:
  type: difference_estimator
  params:
    contact_points: {torso: [[0.125, 0.0, 0.40], [-0.125, 0.0, 0.40]]}
technique:
  # the box the hands hold, at its real mass (box_heavy.yaml simulates it heavy)
  virtual_objects:
    - name: box
      links: [left_hand, right_hand]
      mass: 0.5
      com: [0.0, 0.0, -0.08]
      # a rigid box between the hands closes a kinematic loop: the grasp points keep their
      # relative position (in the torso), the hands may turn against the box (limp clutch)
      closed_loop: {stiffness: 20000.0, damping: 100.0, frame: torso}
