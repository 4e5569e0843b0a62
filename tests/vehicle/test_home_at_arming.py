"""HOME_POSITION: the autopilot's own home update at arming is taken (PX4 sets home at
arming and again at takeoff, ArduCopter at arming), a home that moves later in flight, or
by more than a few metres, is still refused: the fence stays where it was."""

import math

import pytest
from pymavlink.dialects.v20 import ardupilotmega as mav

from flyer.config import VehicleConfig
from flyer.link.url import parse_link_url
from flyer.vehicle.session import HOME_AT_ARMING_M, HOME_AT_ARMING_S, LATLON_TO_M, VehicleSession

LAT0, LON0 = 465_191_000, 65_668_000  # 46.5191, 6.5668 (configs/sim.yaml's home)
PX4_LOITER = (4 << 16) | (3 << 24)  # AUTO.LOITER (px4_custom_mode.h)


class Vehicle:
    """Feeds one session the messages of a vehicle of system 1, component 1."""

    def __init__(self, autopilot: str):
        self.session = VehicleSession(VehicleConfig(autopilot=autopilot),
                                      parse_link_url("udpout:127.0.0.1:9"))
        self.codec = mav.MAVLink(None, srcSystem=1, srcComponent=1)
        self.parser = mav.MAVLink(None)
        self.px4 = autopilot == "px4"

    def send(self, t_s: float, msg) -> None:
        (decoded,) = self.parser.parse_buffer(msg.pack(self.codec))
        self.session._on_message(decoded, t_s)

    def heartbeat(self, t_s: float, armed: bool) -> None:
        base = mav.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED | (
            mav.MAV_MODE_FLAG_SAFETY_ARMED if armed else 0)
        autopilot = mav.MAV_AUTOPILOT_PX4 if self.px4 else mav.MAV_AUTOPILOT_ARDUPILOTMEGA
        mode = PX4_LOITER if self.px4 else 4
        self.send(t_s, self.codec.heartbeat_encode(mav.MAV_TYPE_QUADROTOR, autopilot, base,
                                                   mode, mav.MAV_STATE_ACTIVE))

    def landed_state(self, t_s: float, state: int) -> None:
        self.send(t_s, self.codec.extended_sys_state_encode(0, state))

    def home(self, t_s: float, north_m: float) -> None:
        lat = LAT0 + round(north_m / LATLON_TO_M)
        self.send(t_s, self.codec.home_position_encode(
            lat, LON0, 400_000, 0, 0, 0, [1, 0, 0, 0], 0, 0, 0, 0))

    def position(self, t_s: float, north_m: float, alt_m: float) -> float:
        """GLOBAL_POSITION_INT at `north_m` of LAT0: the session's north about its home."""
        lat = LAT0 + round(north_m / LATLON_TO_M)
        self.send(t_s, self.codec.global_position_int_encode(
            int(t_s * 1000), lat, LON0, 400_000 + int(alt_m * 1000), int(alt_m * 1000),
            0, 0, 0, 0))
        return self.session.state().north_m

    def fly_up(self) -> None:
        """Boot home at LAT0, armed at t 10, off the ground at t 12 (PX4's AUTO.TAKEOFF)."""
        self.heartbeat(0.0, armed=False)
        self.landed_state(0.5, mav.MAV_LANDED_STATE_ON_GROUND)
        self.home(1.0, 0.0)
        assert self.position(1.5, 0.0, 0.0) == pytest.approx(0.0, abs=0.02)
        self.heartbeat(10.0, armed=True)
        self.landed_state(11.5, mav.MAV_LANDED_STATE_ON_GROUND)
        self.landed_state(12.0, mav.MAV_LANDED_STATE_TAKEOFF)
        self.position(12.5, 0.0, 3.0)


@pytest.mark.parametrize("autopilot", ["px4", "ardupilot"])
def test_a_home_set_again_at_arming_is_taken_in_the_climb(autopilot):
    """PX4 v1.15 SITL moved home at arming and takeoff; flyer refused it 60 times as
    moved_in_flight (issue 23). Now the update that arrives in the climb, 2 m from the old
    home, is the fence's centre: the vehicle above it is at north 0."""
    v = Vehicle(autopilot)
    v.fly_up()
    v.home(14.0, 2.0)  # set at takeoff, streamed at 0.5 Hz: it arrives in the air
    assert v.session.home_updates_at_arming == 1
    assert not v.session._rejecting  # no telemetry rejection
    assert v.position(14.5, 2.0, 8.0) == pytest.approx(0.0, abs=0.02)


@pytest.mark.parametrize("autopilot", ["px4", "ardupilot"])
def test_a_home_that_moves_in_flight_is_still_refused(autopilot):
    v = Vehicle(autopilot)
    v.fly_up()
    v.landed_state(13.0, mav.MAV_LANDED_STATE_IN_AIR)
    # later in the flight, by as little as 2 m: refused, the fence stays
    late_s = 12.0 + HOME_AT_ARMING_S + 5.0
    v.home(late_s, 2.0)
    assert v.session._rejecting.get("HOME_POSITION") == late_s
    assert v.position(late_s + 0.5, 2.0, 25.0) == pytest.approx(2.0, abs=0.02)
    # at arming, but further than a GNSS home's noise: refused too
    v2 = Vehicle(autopilot)
    v2.fly_up()
    far_m = HOME_AT_ARMING_M + 3.0
    v2.home(13.0, far_m)
    assert v2.session.home_updates_at_arming == 0
    assert v2.position(13.5, 0.0, 5.0) == pytest.approx(0.0, abs=0.02)
    # a vehicle flyer never saw arm (flyer started in flight): nothing is "at arming"
    v3 = Vehicle(autopilot)
    v3.heartbeat(0.0, armed=True)
    v3.landed_state(0.2, mav.MAV_LANDED_STATE_IN_AIR)
    v3.home(0.5, 0.0)
    v3.home(1.0, 2.0)
    assert v3.session.home_updates_at_arming == 0
    assert v3.position(1.5, 2.0, 25.0) == pytest.approx(2.0, abs=0.02)
    assert math.isfinite(v3.session.state().north_m)
