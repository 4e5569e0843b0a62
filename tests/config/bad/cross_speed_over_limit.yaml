# expect: controller.speed_mps: must be at most safety.max_speed_mps (12), which would clip every command, got 14
controller:
  speed_mps: 14
safety:
  max_speed_mps: 12
