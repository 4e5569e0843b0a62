# expect: vehicle.autopilot: must be the simulated vehicle's (sim.autopilot 'px4': px4), or flyer reads the other autopilot's modes, got 'ardupilot'
vehicle:
  link: sim
  autopilot: ardupilot
sim:
  autopilot: px4
