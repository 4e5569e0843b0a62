"""The wind the vehicle fights, from its tilt against its acceleration (flyer/mapping/wind.py),
on states a point-mass quad with linear drag flies in a known wind."""

import math

from flyer.mapping.wind import G_MPS2, WindEstimator
from flyer.messages import VehicleState


def _circle(wind_n, wind_e, k, *, seconds=90.0, speed=10.0, rate=0.25, hz=30):
    """States of a vehicle flying a circle over the ground in wind: its tilt is what the
    thrust must be (acceleration plus drag on the airspeed), roll after pitch (ZYX)."""
    for i in range(round(seconds * hz)):
        t = i / hz
        course = rate * t
        vn, ve = speed * math.cos(course), speed * math.sin(course)
        an, ae = -speed * rate * math.sin(course), speed * rate * math.cos(course)
        fn, fe = an + k * (vn - wind_n), ae + k * (ve - wind_e)
        yaw = course + 0.3  # the nose need not point along the track
        fwd = fn * math.cos(yaw) + fe * math.sin(yaw)
        right = -fn * math.sin(yaw) + fe * math.cos(yaw)
        pitch = -math.atan2(fwd, G_MPS2)
        roll = math.atan2(right * math.cos(pitch), G_MPS2)
        yield VehicleState(t, t, 4, "GUIDED", True, False, roll, pitch, math.remainder(
            yaw, math.tau), rate, 0.0, 0.0, -25.0, vn, ve, 0.0, 25.0, speed)  # fmt: skip


def test_it_finds_the_wind_and_the_drag():
    est = WindEstimator()
    for s in _circle(0.0, 8.0, 0.5):  # 8 m/s blowing east: from the west, 270
        est.update(s, flying=True)
    e = est.estimate
    assert e is not None
    assert abs(e.speed_mps - 8.0) < 0.3 and abs(e.from_deg - 270.0) < 3.0
    assert abs(e.drag_per_s - 0.5) < 0.03
    assert est.fields() == {"wind_mps": round(e.speed_mps, 1), "wind_from_deg": round(e.from_deg)}


def test_still_air_is_no_wind_and_straight_flight_is_no_estimate():
    est = WindEstimator()
    for s in _circle(0.0, 0.0, 0.4):
        est.update(s, flying=True)
    assert est.estimate is not None and est.estimate.speed_mps < 0.2
    straight = WindEstimator()
    for s in _circle(3.0, 0.0, 0.4, rate=0.0):  # one heading: wind and drag not separable
        straight.update(s, flying=True)
    assert straight.estimate is None
    assert straight.fields() == {"wind_mps": None, "wind_from_deg": None}


def test_hostile_states_are_skipped():
    est = WindEstimator()
    for s in _circle(0.0, 8.0, 0.5, seconds=30.0):
        est.update(s, flying=True)
    before = est.estimate
    nan = VehicleState(1e3, 1e3, 4, "GUIDED", True, False, math.nan, 0.0, 0.0, 0.0, 0.0, 0.0,
                       0.0, math.inf, 0.0, 0.0, 25.0, 0.0)  # fmt: skip
    est.update(nan, flying=True)
    assert est.estimate == before
