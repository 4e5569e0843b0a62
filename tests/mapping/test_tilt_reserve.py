"""controller.tilt_reserve_deg: lean the turn authority keeps out of the turn for wind."""

import math

from flyer.mapping.authority import ACCEL_SHARE, binding_lines, turn_authority
from flyer.messages import Limit, VehicleLimits

G = 9.81
CDEG = 100 * 180 / math.pi


def _profile(angle_cdeg=4500.0):
    """configs/sim.yaml's ArduCopter profile; only the lean can bind a 40 deg bank."""
    return VehicleLimits(
        Limit(13.0, "WPNAV_SPEED=1300", "WPNAV_SPEED", 100),
        Limit(10.0, "WPNAV_ACCEL=1000", "WPNAV_ACCEL", 100),
        Limit(angle_cdeg / CDEG, f"ANGLE_MAX={angle_cdeg:g}", "ANGLE_MAX", CDEG),
        Limit(2.5, "WPNAV_SPEED_UP=250", "WPNAV_SPEED_UP", 100),
        Limit(1.5, "WPNAV_SPEED_DN=150", "WPNAV_SPEED_DN", 100),
        Limit(math.radians(60), "ATC_SLEW_YAW=6000", "ATC_SLEW_YAW", CDEG),
        Limit(3.0, "GUID_TIMEOUT=3", "GUID_TIMEOUT"),
    )


def _bank_deg(reserve_deg, angle_cdeg=4500.0):
    a = turn_authority(_profile(angle_cdeg), 12.0, 0.6, math.radians(40), math.radians(30),
                       tilt_reserve_rad=math.radians(reserve_deg))
    return math.degrees(a.max_bank_rad), a


def test_the_reserve_comes_off_the_lean_before_the_turn_takes_its_share():
    bank0, _ = _bank_deg(0.0)
    bank5, auth = _bank_deg(5.0)
    assert abs(bank0 - 40.0) < 1e-9  # 0.85 g tan(45) allows 40.4: the config's 40 binds
    expected = math.degrees(math.atan(ACCEL_SHARE * math.tan(math.radians(40.0))))
    assert abs(bank5 - expected) < 1e-6  # 35.5 deg: the turn within ANGLE_MAX less 5
    line = next(x for x in binding_lines(auth) if "bank" in x)
    assert "less controller.tilt_reserve_deg=5" in line
    # what lifts it counts the reserve back: atan(tan(40) / 0.85) + 5 = 49.63 deg, 4963
    # cdeg, written up to 3 digits
    assert "ANGLE_MAX >= 4970 would lift it" in line
    assert _bank_deg(5.0, angle_cdeg=4500.0 + 500.0)[0] >= 40.0 - 1e-9


def test_an_unusable_reserve_keeps_no_reserve_and_a_huge_one_no_turn():
    assert _bank_deg(math.nan)[0] == _bank_deg(0.0)[0]
    assert _bank_deg(-5.0)[0] == _bank_deg(0.0)[0]
    assert _bank_deg(60.0)[0] == 0.0
