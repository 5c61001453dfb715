duration: 0.1
nodes:
  f1:
    type: lowpass
    inputs: {motion: B}
    outputs: {motion: A}
  f2:
    type: lowpass
    inputs: {motion: A}
    outputs: {motion: B}
