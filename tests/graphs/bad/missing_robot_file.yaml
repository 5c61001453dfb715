duration: 0.1
defaults:
  robot: robots/nowhere.yaml
nodes:
  source:
    type: sine
    params: {joints: [a]}
