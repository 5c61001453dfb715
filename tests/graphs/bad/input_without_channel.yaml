duration: 0.1
nodes:
  source:
    type: sine
    params: {joints: [a]}
    outputs: {motion: PRIMARY}
  filter:
    type: lowpass
    inputs: {motion: {delay: 1}}
    outputs: {motion: OUT}
