# expect: safety.floor_max_mps: must be greater than safety.max_descent_mps (4), or a full dive sinks through the floor, got 3
safety:
  floor_max_mps: 3       # a full dive at 4 m/s beats a 3 m/s push
  max_descent_mps: 4
