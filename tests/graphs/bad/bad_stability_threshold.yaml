duration: 0.1
checks:
  stability:
    min_phase_margn_deg: 30
nodes:
  source:
    type: sine
    params: {joints: [a]}
