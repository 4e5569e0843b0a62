# expect: inputs.paddles.serial.device: must be another port than vehicle.link (one device per port), got '/dev/ttyUSB0'
vehicle:
  link: serial:/dev/ttyUSB0:57600
inputs:
  paddles:
    source: serial
    serial:
      device: /dev/ttyUSB0
