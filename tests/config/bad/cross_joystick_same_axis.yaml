# expect: inputs.paddles.joystick.pitch_axis: must differ from inputs.paddles.joystick.roll_axis (1), got 1
inputs:
  paddles:
    source: joystick
    joystick:
      roll_axis: 1
      pitch_axis: 1
