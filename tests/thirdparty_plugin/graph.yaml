# Uses the third-party 'scale' node between a builtin source and sink.
duration: 0.5
nodes:
  source:
    type: sine
    params: {joints: [a, b], amplitude: 0.25}
    outputs: {motion: PRIMARY}
  scale:
    type: scale
    params: {factor: 3.0}
    inputs: {motion: PRIMARY}
    outputs: {motion: SCALED}
  sink:
    type: npz_sink
    params: {path: scaled.npz}
    inputs: {motion: SCALED}
