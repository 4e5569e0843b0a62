"""The live browser view: pilot view (3D, for the rig's screen) and operator view."""
