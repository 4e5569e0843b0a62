# A signing key file that is not there: a config error at load (check-config says it),
# not a traceback once the simulated vehicle or the link starts.
# expect: safety.signing_key_file: /nonexistent/flyer/signing.key: not there
# expect: sim.signing_key_file: /nonexistent/flyer/vehicle.key: not there
safety:
  signing_key_file: /nonexistent/flyer/signing.key
sim:
  signing_key_file: /nonexistent/flyer/vehicle.key
