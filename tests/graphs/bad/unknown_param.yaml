duration: 0.1
nodes:
  source:
    type: sine
    params: {joints: [a], amplitud: 0.2}
    outputs: {motion: PRIMARY}
