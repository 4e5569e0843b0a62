# expect: safety.max_yaw_rate_dps: must be at least 39.4, the turn rate g * tan(controller.max_bank_deg) / controller.speed_mps (40 deg at 12 m/s), got 30
safety:
  max_yaw_rate_dps: 30     # a 40 deg bank at 12 m/s turns at 39.3 deg/s (shown rounded up)
