# expect: vehicle.auto_takeoff.altitude_m: must be at most safety.geofence_ceiling_m (60) less its 10 m push band, 50, got 55
vehicle:
  auto_takeoff:
    enabled: true
    altitude_m: 55
safety:
  geofence_ceiling_m: 60
