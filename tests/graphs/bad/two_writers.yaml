duration: 0.1
nodes:
  a:
    type: sine
    params: {joints: [a]}
    outputs: {motion: PRIMARY}
  b:
    type: hold
    params: {joints: [a]}
    outputs: {motion: PRIMARY}
