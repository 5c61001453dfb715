duration: 0.1
nodes:
  source:
    type: sine
    params: {joints: [a]}
    outputs: {motion: PRIMARY}
  sink:
    type: npz_sink
    params: {path: out.npz}
    inputs: {state: PRIMARY}
