duration: 0.1
clok: {mode: lockstep}
nodes:
  source:
    type: sine
    params: {joints: [a]}
