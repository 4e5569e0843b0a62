# expect: feedback.fan.full_speed_mps: must be at least controller.speed_mps (12), or the fan is at full all through level flight, got 10
feedback:
  fan:
    full_speed_mps: 10
