"""`flyer preflight`: everything a field day needs checked before the safety pilot takes off.

- observation.py: what was seen, as plain data (no I/O);
- checks.py: one pure function per check, an Observation in, a Check (PASS / WARN / FAIL
  and the reason in a person's words) out;
- observe.py: the I/O: connects exactly as `flyer run` does, asks only harmless questions
  (REQUEST_MESSAGE, PARAM_REQUEST_READ, TIMESYNC, RUN_PREARM_CHECKS), steers nothing and
  sets nothing unless asked to set the parameter profile;
- devices.py: the configured devices, opened through the same registry as `flyer run`.

docs/preflight.md says what each check looks at and what it cannot check.
"""
