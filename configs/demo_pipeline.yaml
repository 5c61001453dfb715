# A minimal pipeline: a source, a processing stage and a sink, no robot needed.
name: demo_pipeline
duration: 2.0
clock: {mode: lockstep, rate_hz: 1000}
record: logs/demo_pipeline.lcmlog
nodes:
  source:
    type: sine
    params: {joints: [j1, j2, j3], amplitude: 0.5, frequency_hz: 1.0, phase_step: 0.3}
    outputs: {motion: PRIMARY}
  filter:
    type: lowpass
    params: {cutoff_hz: 3.0}
    inputs: {motion: PRIMARY}
    outputs: {motion: FILTERED}
  sink:
    type: npz_sink
    params: {path: logs/demo_pipeline.npz}
    inputs: {motion: FILTERED}
