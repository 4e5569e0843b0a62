# expect: inputs.paddles.max_age_s: must be longer than one period of inputs.paddles.rate_hz (4 Hz: 0.25 s), or every sample is lost before the next, got 0.2
inputs:
  paddles:
    source: scripted
    rate_hz: 4
    max_age_s: 0.2
