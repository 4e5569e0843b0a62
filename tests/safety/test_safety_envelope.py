import math

from hypothesis import given
from hypothesis import strategies as st

from flyer.config import SafetyConfig
from flyer.messages import VelocityCommand
from flyer.safety.envelope import (
    STOP_SHORT_M,
    Fence,
    fence_push,
    limit_command,
    shape_command,
    stop_distance_m,
)

CFG = SafetyConfig()
anything = st.floats(allow_nan=True, allow_infinity=True)
position = st.floats(-1000, 1000)


def cmd(vx=12.0, vy=0.0, vz=0.0, yaw=0.0):
    return VelocityCommand(vx, vy, vz, yaw, 0.0)


def test_limits_clip_speed_climb_descent_and_yaw_rate():
    out, limited = limit_command(cmd(30.0, 40.0, -9.0, 5.0), CFG)
    assert limited
    assert math.hypot(out.vx_mps, out.vy_mps) == 15.0
    assert out.vx_mps / out.vy_mps == 30.0 / 40.0  # direction kept
    assert out.vz_up_mps == -4.0
    assert out.yaw_rate_rps == math.radians(90)
    out, limited = limit_command(cmd(0, 0, 9.0, -5.0), CFG)
    assert out.vz_up_mps == 6.0 and out.yaw_rate_rps == -math.radians(90)


def test_a_command_inside_the_limits_passes_untouched():
    c = cmd(8.442, 8.463, 1.050, 0.472)
    out, limited = limit_command(c, CFG)
    assert out is c and not limited


@given(anything, anything, anything, anything, anything, anything, anything, anything)
def test_every_output_finite_and_within_limits(vx, vy, vz, yaw, n, e, alt, heading):
    c = VelocityCommand(vx, vy, vz, yaw, 0.0)
    r = shape_command(c, n, e, alt, heading, CFG)
    out = r.cmd
    for v in (out.vx_mps, out.vy_mps, out.vz_up_mps, out.yaw_rate_rps):
        assert math.isfinite(v)
    assert math.hypot(out.vx_mps, out.vy_mps) <= CFG.max_speed_mps + 1e-9
    assert -CFG.max_descent_mps - 1e-9 <= out.vz_up_mps <= CFG.max_climb_mps + 1e-9
    assert abs(out.yaw_rate_rps) <= math.radians(CFG.max_yaw_rate_dps) + 1e-12


def test_a_full_dive_cannot_cancel_the_floor():
    """The dive is limited before the floor's push is added (alone they would balance
    2 m under: max_descent 4 m/s against 2 m/s per m), and braked to stand where the
    vehicle can stop within floor_margin_m under the floor."""
    dive = cmd(10.4, 0.0, -6.93)
    depth_for_zero = None
    for depth_cm in range(0, 600):
        alt = CFG.floor_m - depth_cm / 100
        vz = shape_command(dive, 0, 0, alt, 0, CFG).cmd.vz_up_mps
        if vz >= 0 and depth_for_zero is None:
            depth_for_zero = depth_cm / 100
    assert depth_for_zero == CFG.floor_margin_m - STOP_SHORT_M


def test_floor_push_continuous_at_the_floor():
    just_above = shape_command(cmd(), 0, 0, CFG.floor_m + 1e-9, 0, CFG)
    just_below = shape_command(cmd(), 0, 0, CFG.floor_m - 1e-9, 0, CFG)
    assert abs(just_above.cmd.vz_up_mps - just_below.cmd.vz_up_mps) < 1e-6


@given(position, position, st.floats(-math.pi, math.pi))
def test_fence_pushes_toward_home(n, e, yaw):
    state, px, py, _ = fence_push(n, e, 30.0, yaw, CFG)
    r = math.hypot(n, e)
    if r > CFG.geofence_radius_m:
        assert state == Fence.BREACH
    elif r > CFG.geofence_radius_m - CFG.geofence_margin_m + 1e-6:
        assert state == Fence.MARGIN
        # back to NED: the push points at home
        c, s = math.cos(yaw), math.sin(yaw)
        pn, pe = c * px - s * py, s * px + c * py
        assert pn * n + pe * e < 0
    else:
        assert (state, px, py) == (Fence.INSIDE, 0.0, 0.0)


def test_breach_hovers_and_ceiling_pushes_down():
    r = shape_command(cmd(), 400.0, 0.0, 30.0, 0.0, CFG)
    assert r.fence == Fence.BREACH
    assert (r.cmd.vx_mps, r.cmd.vy_mps, r.cmd.vz_up_mps, r.cmd.yaw_rate_rps) == (0, 0, 0, 0)
    near_ceiling = shape_command(cmd(), 0.0, 0.0, CFG.geofence_ceiling_m - 2.0, 0.0, CFG)
    assert near_ceiling.fence == Fence.MARGIN and near_ceiling.cmd.vz_up_mps < 0


def test_unknown_position_is_never_inside_and_stops_that_motion():
    # Nothing known: no push invented, and no motion the envelope cannot check (the
    # blind failsafe hovers once it lasts safety.blind_hover_s).
    r = shape_command(cmd(12.0, 0.0, 3.0), math.nan, math.nan, math.nan, math.nan, CFG)
    assert r.fence == Fence.UNKNOWN and r.cmd.vx_mps == 0.0 and r.cmd.vz_up_mps == 0.0
    assert r.cmd.yaw_rate_rps == 0.0 and r.floor_push_mps == 0.0
    # altitude known, position not: the vertical limits act, horizontal motion stops
    r = shape_command(cmd(12.0, 0.0, -3.0), math.nan, math.nan, 50.0, 0.0, CFG)
    assert r.fence == Fence.UNKNOWN and r.cmd.vx_mps == 0.0 and r.cmd.vz_up_mps == -3.0


def test_one_nan_does_not_turn_the_fence_off():
    # issue 16 item 3: each limit on what is known
    state, *_ = fence_push(1000.0, 0.0, math.nan, 0.0, CFG)  # far beyond, altitude unknown
    assert state == Fence.BREACH
    assert shape_command(cmd(0, 0, -4.0), 1000.0, 0.0, math.nan, 0.0, CFG).cmd == cmd(0, 0, 0)
    state, *_ = fence_push(0.0, 0.0, 125.0, math.nan, CFG)  # above the ceiling, no heading
    assert state == Fence.BREACH
    hover = shape_command(cmd(12.0, 0, 6.0), 0.0, 0.0, 125.0, math.nan, CFG).cmd
    assert (hover.vx_mps, hover.vz_up_mps) == (0.0, 0.0)
    state, *_ = fence_push(math.nan, 5.0, 30.0, 0.0, CFG)
    assert state == Fence.UNKNOWN


@given(
    st.floats(-20, 20), st.floats(-20, 20), st.floats(-10, 10),
    st.floats(0, 400), st.floats(0, 200), st.floats(-math.pi, math.pi),
)  # fmt: skip
def test_braking_leaves_room_to_stop_before_ceiling_fence_and_floor(vx, vy, vz, r, alt, yaw):
    # From any position inside, the shaped command can be stopped (reaction, then the
    # configured deceleration) before the ceiling, the fence and floor_margin under the floor.
    n, e = r * math.cos(yaw + 0.3), r * math.sin(yaw + 0.3)
    out = shape_command(cmd(vx, vy, vz), n, e, alt, yaw, CFG)
    if out.fence == Fence.BREACH:
        assert out.cmd == cmd(0.0, 0.0, 0.0)
        return
    t, a_v, a_h = CFG.stop_reaction_s, CFG.vertical_accel_mps2, CFG.horizontal_accel_mps2
    up = max(0.0, out.cmd.vz_up_mps)
    down = max(0.0, -out.cmd.vz_up_mps)
    assert alt + stop_distance_m(up, a_v, t) <= CFG.geofence_ceiling_m + 1e-6
    if down:
        assert alt - stop_distance_m(down, a_v, t) >= CFG.floor_m - CFG.floor_margin_m - 1e-6
    c, s = math.cos(yaw), math.sin(yaw)
    outward = (out.cmd.vx_mps * (c * n + s * e) + out.cmd.vy_mps * (-s * n + c * e)) / max(r, 1e-9)
    if r > 0 and outward > 0:
        assert r + stop_distance_m(outward, a_h, t) <= CFG.geofence_radius_m + 1e-6
