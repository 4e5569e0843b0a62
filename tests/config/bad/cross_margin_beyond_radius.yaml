# expect: safety.geofence_margin_m: must be less than safety.geofence_radius_m (100), or the fence pushes toward home everywhere, got 150
safety:
  geofence_radius_m: 100
  geofence_margin_m: 150
inputs:
  paddles:
    source: none
