duration: 0.1
bus: tcp://localhost:7667
nodes:
  source:
    type: sine
    params: {joints: [a]}
