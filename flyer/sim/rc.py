"""The safety pilot's RC transmitter as the simulated vehicle receives it (RC_Channels).

Pure: no I/O. Sixteen channels in PWM microseconds: sticks centred at 1500, the throttle
(channel 3) at 1000, the flight mode switch on FLTMODE_CH (default 5) in one of its six
positions. RC_Channel::read_mode_switch (libraries/RC_Channel/RC_Channel.cpp) reads a
position from the PWM: below 1231 is 1, 1361 2, 1491 3, 1621 4, 1750 5, above 6; the mode
of position n is the parameter FLTMODEn (ArduCopter/Parameters.cpp, all STABILIZE by
default). With the transmitter off nothing arrives: RC_CHANNELS carries no channel. Only
a receiver never seen since boot makes the arming checks say "RC not found", and only with
FS_THR_ENABLE on and the RC arming check on (ArduCopter/AP_Arming_Copter.cpp
`rc_throttle_failsafe_checks`: `!rc().has_had_rc_receiver()`); SYS_STATUS sets its
RC_RECEIVER bit present once a receiver was seen, healthy while it is not in radio
failsafe (ArduCopter/GCS_Copter.cpp update_vehicle_sensor_status_flags).
"""

from __future__ import annotations

from flyer.sim.params import ParamStore
from flyer.vehicle.modes import switch_position

CHANNELS = 16
CENTRE_PWM = 1500
THROTTLE_LOW_PWM = 1000
# the PWM in the middle of each switch position (RC_Channel::read_mode_switch's bands)
POSITION_PWM = (1165, 1295, 1425, 1555, 1685, 1815)


class RcInput:
    """What the receiver hands the autopilot; `transmitter_on` False: nothing at all."""

    def __init__(self, params: ParamStore, transmitter_on: bool = True) -> None:
        self.params = params
        self.ever_seen = False  # rc().has_had_rc_receiver(): a receiver since boot
        self.transmitter_on = transmitter_on
        self.pwm = [CENTRE_PWM] * CHANNELS
        self.pwm[2] = THROTTLE_LOW_PWM  # channel 3: throttle down, on the ground
        self.set_switch(1)

    @property
    def transmitter_on(self) -> bool:
        return self._on

    @transmitter_on.setter
    def transmitter_on(self, on: bool) -> None:
        self._on = on
        self.ever_seen = self.ever_seen or on

    @property
    def mode_channel(self) -> int:
        """FLTMODE_CH, 1-based."""
        return max(1, min(CHANNELS, int(self.params["FLTMODE_CH"])))

    def set_switch(self, position: int) -> None:
        """Flip the mode switch to `position` (1..6)."""
        self.pwm[self.mode_channel - 1] = POSITION_PWM[max(1, min(6, position)) - 1]

    def switch_mode(self) -> int:
        """The flight mode the switch selects: FLTMODEn of its position."""
        position = switch_position(self.pwm[self.mode_channel - 1])
        return int(self.params[f"FLTMODE{position}"])

    def channels(self) -> tuple[int, list[int]]:
        """(chancount, 18 raw values) for RC_CHANNELS; none while the transmitter is off."""
        if not self.transmitter_on:
            return 0, [0] * 18
        return CHANNELS, [*self.pwm, 0, 0]

    def throttle_failsafe(self) -> bool:
        """FS_THR_ENABLE with the throttle under FS_THR_VALUE, or no transmitter."""
        if int(self.params["FS_THR_ENABLE"]) == 0:
            return False
        return not self.transmitter_on or self.pwm[2] < self.params["FS_THR_VALUE"]


__all__ = ["CHANNELS", "POSITION_PWM", "RcInput"]
