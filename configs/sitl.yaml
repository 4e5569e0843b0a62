# flyer against ArduPilot's own simulator (SITL), for anyone who has it:
#   sim_vehicle.py -v ArduCopter --console --map     (or: arducopter -S --model + --defaults ...)
#   flyer run --config configs/sitl.yaml --duration 60 --summary s.json
# SITL's first serial port listens on TCP 5760. flyer takes off by itself, as with the
# embedded vehicle (configs/sim.yaml); every key not listed takes its default (docs/config.md).
#
# The profile below is what lets Appendix A fly on a real ArduCopter: with stock
# parameters (WPNAV_ACCEL 250 cm/s^2, ANGLE_MAX 3000 cdeg, WPNAV_SPEED 1000 cm/s) the paper's
# 40 deg turns at 12 m/s need 8.2 m/s^2 that the vehicle will not give, and it brakes into
# every loop (measured on SITL V4.7-dev: 10th percentile 2.2 m/s, lowest 0.3 m/s). With
# WPNAV_ACCEL 800, WPNAV_SPEED 1300, ANGLE_MAX 4500 it flew a round figure-8 at 10.3-11 m/s.
# flyer's turn authority keeps 15 % of the acceleration in reserve (docs/mapping.md), so
# WPNAV_ACCEL is 1000 here: 0.85 * 10 m/s^2 >= g tan(40 deg). Without a profile, flyer
# still flies within what the vehicle says, with a wider turn: the log names each bound.

vehicle:
  link: tcp:127.0.0.1:5760   # SITL's SERIAL0
  autopilot: ardupilot
  telemetry_hz: 30           # a TCP link has the room
  auto_takeoff:
    enabled: true            # GUIDED, arm, take off: simulation only
    altitude_m: 22
  params:                    # set after connect, each verified by its echo, before arming
    WPNAV_SPEED: 1300        # cm/s (stock 1000): room above controller.speed_mps 12 m/s
    WPNAV_ACCEL: 1000        # cm/s^2 (stock 250): the 40 deg turn's 8.2 m/s^2 with 15 % spare
    ANGLE_MAX: 4500          # cdeg (stock 3000): g tan(45) = 9.8 m/s^2 of lean
    GUID_OPTIONS: 4          # bit 2 IgnorePilotYaw (ArduCopter/mode.h, ModeGuided::Option):
                             # SITL's RC yaw channel does not replace flyer's yaw rate
    PSC_JERK_XY: 20          # m/s^3 (stock 5): AC_PosControl's velocity shaping follows a
                             # change in WPNAV_ACCEL / PSC_JERK_XY s: 2 s at 1000 and 5, too
                             # slow for a turning setpoint (the turn authority bounds it)
  params_restore: true       # SITL keeps its EEPROM (eeprom.bin): put the old values back
  params_timeout_s: 10

controller:
  mode: attitude
  speed_mps: 12
  max_bank_deg: 40

inputs:
  paddles:
    source: scripted         # the figure-8 pilot around two balloons

records:
  enabled: true
  root: flights
