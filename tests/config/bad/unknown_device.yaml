# Device sections do not exist yet (issue 3): they must not pass silently.
# expect: inputs.paddles.port: unknown key (known here: source, max_age_s, rate_hz, change_deg, scripted, serial, joystick, left, right)
inputs:
  paddles:
    port: serial:/dev/ttyACM0:115200
