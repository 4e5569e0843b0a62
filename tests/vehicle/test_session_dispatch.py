"""The session's dispatch of the vehicle's messages: `_dispatch` says, as a bool, whether a
gate rejected the message (the caller may count it), for every kind it takes."""

import pytest
from pymavlink.dialects.v20 import ardupilotmega as mav

from flyer.config import VehicleConfig
from flyer.link.url import parse_link_url
from flyer.vehicle.session import VehicleSession

MESSAGES = {
    "HEARTBEAT": lambda m: m.heartbeat_encode(mav.MAV_TYPE_QUADROTOR,
                                              mav.MAV_AUTOPILOT_ARDUPILOTMEGA, 0, 4, 4),
    "PARAM_VALUE": lambda m: m.param_value_encode(b"WPNAV_ACCEL", 250.0,
                                                  mav.MAV_PARAM_TYPE_REAL32, 1, 0),
    "STATUSTEXT": lambda m: m.statustext_encode(6, b"PreArm: RC not found"),
    "ATTITUDE": lambda m: m.attitude_encode(0, float("nan"), 0.0, 0.0, 0.0, 0.0, 0.0),
}
REJECTED = {"ATTITUDE"}  # NaN roll: the gate's


@pytest.mark.parametrize("kind", list(MESSAGES))
def test_dispatch_answers_a_bool_for_every_kind(kind):
    session = VehicleSession(VehicleConfig(), parse_link_url("udpout:127.0.0.1:9"))
    taken = []
    session.on_param_value = lambda msg, t_s: taken.append(msg.get_type())
    codec = mav.MAVLink(None, srcSystem=1, srcComponent=1)
    (msg,) = mav.MAVLink(None).parse_buffer(MESSAGES[kind](codec).pack(codec))
    rejected = session._dispatch(msg, kind, 1.0)
    assert rejected is (kind in REJECTED)
    if kind == "PARAM_VALUE":
        assert taken == ["PARAM_VALUE"]  # handed to the parameter client
