"""The speed the vehicle holds (flyer/mapping/sustained.py) and the turn flown with it."""

import math

from flyer.config import G_MPS2, ControllerConfig
from flyer.mapping.fixed_wing import fixed_wing_components
from flyer.mapping.sustained import WINDOW, SustainedSpeed
from flyer.messages import VehicleState, VelocityCommand


def _state(t_s, speed, *, yaw_rate=0.0, climb=0.0):
    return VehicleState(t_s, t_s, 4, "GUIDED", True, False, 0.0, 0.0, 0.0, yaw_rate,
                        0.0, 0.0, -25.0, speed, 0.0, -climb, 25.0, speed)  # fmt: skip


def _sent(speed, yaw_rate=0.0):
    return VelocityCommand(speed, 0.0, 0.0, yaw_rate, 0.0)


def _fly(est, t0, seconds, speed, *, sent=12.0, yaw_rate=0.0, hz=30, steering=True):
    lines = []
    for i in range(round(seconds * hz)):
        state = _state(t0 + i / hz, speed, yaw_rate=yaw_rate)
        lines += est.update(state, _sent(sent), steering)
    return lines


def test_it_settles_on_straight_legs_and_says_so_once():
    est = SustainedSpeed()
    assert est.speed_mps is None and est.turn_speed_mps(12.0) is None
    lines = _fly(est, 0.0, 10.0, 9.5)
    assert abs(est.speed_mps - 9.5) < 1e-9
    assert est.turn_speed_mps(12.0) == 9.5 and est.turn_speed_mps(8.0) == 8.0
    assert len([x for x in lines if "settled" in x]) == 1
    assert len([x for x in lines if "cannot reach controller.speed_mps" in x]) == 1
    assert any("holds 9.5 m/s" in x for x in lines)
    assert _fly(est, 10.0, 10.0, 9.6) == []  # 1 %: no news


def test_turns_climbs_and_stale_states_do_not_count():
    est = SustainedSpeed()
    _fly(est, 0.0, 30.0, 5.0, yaw_rate=0.3)  # turning
    for i in range(300):  # climbing
        est.update(_state(30 + i / 30, 5.0, climb=2.0), _sent(12.0), True)
    for _ in range(300):  # the same state again and again
        est.update(_state(50.0, 5.0), _sent(12.0), True)
    assert est.speed_mps is None
    _fly(est, 60.0, 10.0, 5.0, steering=False)  # the safety pilot has it
    assert est.estimate.samples == 0 and est.speed_mps is None


def test_an_outlier_does_not_move_it_and_a_real_change_is_said_again():
    est = SustainedSpeed()
    _fly(est, 0.0, 20.0, 9.5)
    _fly(est, 20.0, 1.5, 3.0)  # a gust, a second and a half of it
    assert abs(est.speed_mps - 9.5) < 1e-9
    lines = _fly(est, 30.0, 60.0, 11.0)  # lighter drag: it really holds more now
    assert abs(est.speed_mps - 11.0) < 1e-9
    assert any("changed from 9.5" in x for x in lines)
    lines = _fly(est, 100.0, 60.0, 12.0)
    assert any("reaches the commanded speed again" in x for x in lines)


def test_its_memory_is_bounded():
    est = SustainedSpeed()
    _fly(est, 0.0, 600.0, 9.5)
    assert est.estimate.samples == WINDOW


def test_the_turn_at_the_sustained_speed_is_the_coordinated_one():
    c = ControllerConfig()
    phi = math.radians(20.0)
    args = (phi, 0.0, 12.0, c.yaw_gain, math.radians(40), math.radians(30))
    r12 = fixed_wing_components(*args)[3]
    assert abs(r12 - G_MPS2 * math.tan(phi) / 12.0) < 1e-9
    vx9, vy9, _vz9, r9 = fixed_wing_components(*args, turn_speed_mps=9.5)
    assert abs(r9 - G_MPS2 * math.tan(phi) / 9.5) < 1e-9  # g tan(phi) / v_sustained
    assert abs(math.hypot(vx9, vy9) - 12.0) < 1e-9  # the command keeps its length
    # never faster than the command, and an unusable speed is the paper's v
    assert fixed_wing_components(*args, turn_speed_mps=20.0)[3] == r12
    for bad in (math.nan, 0.0, -3.0, math.inf):
        assert fixed_wing_components(*args, turn_speed_mps=bad)[3] == r12


def test_in_wind_the_turn_speed_follows_the_course():
    """Top airspeed 15, wind 8 from the north: upwind 7 over the ground, downwind it makes
    the command, across sqrt(15^2 - 8^2) = 12.7."""
    est = SustainedSpeed()
    wind_n, wind_e = -8.0, 0.0  # the air moves south
    for i in range(600):  # straight legs north, short of the 12 sent
        t = i / 30
        est.update(VehicleState(t, t, 4, "GUIDED", True, False, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0,
                                -25.0, 7.0, 0.0, 0.0, 25.0, 7.0), _sent(12.0), True)  # fmt: skip
    assert abs(est.speed_mps - 7.0) < 1e-9
    assert est.turn_speed_at(10.0, 0.0, None, None) == 7.0  # no wind known: the median
    assert abs(est.turn_speed_at(10.0, 0.0, wind_n, wind_e) - 7.0) < 1e-9  # upwind
    assert est.turn_speed_at(-10.0, 0.0, wind_n, wind_e) > 12.0  # downwind: capped by the caller
    assert abs(est.turn_speed_at(0.0, 10.0, wind_n, wind_e) - math.sqrt(15**2 - 8**2)) < 1e-9
    assert est.turn_speed_at(0.5, 0.0, wind_n, wind_e) == 7.0  # no course at 0.5 m/s
    reached = SustainedSpeed()  # a vehicle that makes its command: the one median
    _fly(reached, 0.0, 20.0, 12.0)
    assert reached.turn_speed_at(-10.0, 0.0, wind_n, wind_e) == 12.0
