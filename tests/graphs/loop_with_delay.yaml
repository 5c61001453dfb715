# A feedback loop closed through a declared one-tick delay: 'mix' reads the filter's output of
# the previous tick. Uses the test-only 'mix' node of tests/test_scheduler.py.
duration: 0.2
nodes:
  source:
    type: sine
    params: {joints: [a]}
    outputs: {motion: PRIMARY}
  mix:
    type: mix
    inputs:
      motion: PRIMARY
      feedback: {channel: FILTERED, delay: 1}
    outputs: {motion: MIXED}
  filter:
    type: lowpass
    inputs: {motion: MIXED}
    outputs: {motion: FILTERED}
