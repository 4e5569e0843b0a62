# expect: safety.floor_gain_per_s: must be greater than safety.max_descent_mps / safety.floor_m (4 / 5), or a full dive settles at or under the ground, got 0.5
safety:
  floor_m: 5
  floor_gain_per_s: 0.5  # a 4 m/s dive settles 8 m under a 5 m floor
  floor_max_mps: 6
  max_descent_mps: 4
inputs:
  paddles:
    scripted:
      altitude_m: 25
