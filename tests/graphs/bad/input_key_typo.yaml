duration: 0.1
nodes:
  source:
    type: sine
    params: {joints: [a]}
    outputs: {motion: PRIMARY}
  filter:
    type: lowpass
    inputs: {motion: {channel: PRIMARY, dealy: 1}}
    outputs: {motion: OUT}
