# expect: vehicle.auto_takeoff.altitude_m: must be above safety.floor_m (20), which would push it up all the time, got 15
vehicle:
  auto_takeoff:
    enabled: true
    altitude_m: 15
safety:
  floor_m: 20
