# expect: inputs.paddles.scripted.altitude_m: must be above safety.floor_m (20), which would push it up all the time, got 18
inputs:
  paddles:
    source: scripted
    scripted:
      altitude_m: 18
safety:
  floor_m: 20
