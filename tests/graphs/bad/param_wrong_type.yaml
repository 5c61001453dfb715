duration: 0.1
nodes:
  source:
    type: sine
    params:
      joints: [a]
      frequency_hz: fast
    outputs: {motion: PRIMARY}
