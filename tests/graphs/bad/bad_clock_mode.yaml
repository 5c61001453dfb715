duration: 0.1
clock: {mode: fast}
nodes:
  source:
    type: sine
    params: {joints: [a]}
