duration: 0.1
nodes:
  source:
    type: sine
    params:
      joints: [a]
      amplitude: .nan
