duration: -1
nodes:
  source:
    type: sine
    params: {joints: [a]}
