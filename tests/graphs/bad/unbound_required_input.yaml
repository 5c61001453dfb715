duration: 0.1
nodes:
  filter:
    type: lowpass
    outputs: {motion: OUT}
