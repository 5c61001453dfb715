duration: 0.1
nodes:
  "my source":
    type: sine
    params: {joints: [a]}
