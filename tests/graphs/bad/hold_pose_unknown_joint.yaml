duration: 0.1
nodes:
  source:
    type: hold
    params:
      joints: [a, b]
      pose: {c: 0.1}
    outputs: {motion: PRIMARY}
