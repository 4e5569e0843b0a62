# expect: vehicle.auto_takeoff.enabled: simulation only, and a serial link is a radio to a real vehicle (vehicle.link 'serial:/dev/ttyUSB0:57600'): the safety pilot takes off and picks GUIDED, got true
vehicle:
  link: serial:/dev/ttyUSB0:57600
  auto_takeoff:
    enabled: true
