# expect: vehicle.telemetry_timeout_s: must be at least two periods of vehicle.telemetry_hz (2 Hz: 1 s), or one late message trips the telemetry failsafe, got 0.5
vehicle:
  telemetry_hz: 2
  telemetry_timeout_s: 0.5
