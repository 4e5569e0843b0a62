# expect: sim.radio.enabled: the emulated radio sits between flyer and the simulated vehicle, so it needs vehicle.link 'sim', got true (vehicle.link 'udpin:0.0.0.0:14550')
vehicle:
  link: udpin:0.0.0.0:14550
sim:
  radio:
    enabled: true
