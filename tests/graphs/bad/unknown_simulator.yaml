duration: 0.1
defaults:
  simulator: exudin
nodes:
  source:
    type: sine
    params: {joints: [a]}
