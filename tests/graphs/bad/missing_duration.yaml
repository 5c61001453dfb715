nodes:
  source:
    type: sine
    params: {joints: [a]}
