"""Metrics and verdicts of the open-loop standard tests, one pure function per test, from a
recorded series (docs/standard_tests.md): the same from an in-process run, a graph run or a
bag (each gives a ``RunResult`` with the columns of ``series.COL`` and the driver's δf).

- ``sine_with_dwell``: FMVSS 126 S5.2/S5.3 (UN R140 §5.2): yaw-rate ratios, lateral
  displacement, verdict.
- ``step_response``: ISO 7401:2011: step-steer response times and overshoot; the frequency
  response (gain, phase, resonance) from a sweep.
- ``steady_state_circular``: ISO 4138:2012: understeer and sideslip gradients.
- ``signals``: what they share (lateral acceleration, the steer of a run, crossings).
"""
