# expect: vehicle.auto_takeoff.enabled: not supported with autopilot 'px4' (its takeoff leaves OFFBOARD); take off by RC or QGC and switch to OFFBOARD, got true
vehicle:
  link: udpin:127.0.0.1:14540   # PX4 SITL's offboard port
  autopilot: px4
  auto_takeoff:
    enabled: true
