duration: 0.1
nodes:
  source:
    type: sinus
    outputs: {motion: PRIMARY}
