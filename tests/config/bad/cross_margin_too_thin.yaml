# expect: safety.geofence_margin_m: must be at least controller.speed_mps / safety.geofence_gain_per_s (24 m), the depth at which the fence's push stops a vehicle flying straight out; less ends every approach in a breach (hover), got 10
safety:
  geofence_margin_m: 10    # 12 m/s against 0.5 /s needs 24 m to stop
  geofence_gain_per_s: 0.5
