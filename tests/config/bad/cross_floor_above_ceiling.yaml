# expect: safety.floor_m: must be at least 13 m below safety.geofence_ceiling_m (60): the ceiling pushes down over its last 10 m and the floor's push band is 3 m (safety.floor_max_mps / safety.floor_gain_per_s), got 80
# expect: inputs.paddles.scripted.altitude_m: must be above safety.floor_m (80), which would push it up all the time, got 25
safety:
  floor_m: 80
  geofence_ceiling_m: 60
