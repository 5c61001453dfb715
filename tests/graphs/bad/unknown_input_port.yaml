duration: 0.1
nodes:
  source:
    type: sine
    params: {joints: [a]}
    outputs: {motion: PRIMARY}
  filter:
    type: lowpass
    inputs: {motoin: PRIMARY}
    outputs: {motion: OUT}
