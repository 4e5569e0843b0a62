# expect: inputs.paddles.scripted: the figure-8 reaches 277 m from home (centre_north_m, centre_east_m, separation_m, loop_radius_m), beyond safety.geofence_radius_m less safety.geofence_margin_m (260 m)
inputs:
  paddles:
    source: scripted
    scripted:
      centre_east_m: 200   # the east loop reaches 277 m from home
safety:
  geofence_radius_m: 300
  geofence_margin_m: 40
