"""The flight envelope: geofence, ceiling, floor and command limits, on every command.

Pure code. The altitude floor's push lives in flyer.mapping.floor (the paper's own safety
term); this module adds what a field day needs on top: a fence around home, a ceiling,
hard limits on speed, climb, descent and yaw rate, and braking bounds that make the
ceiling and the fence hold against any command within the limits.

Order matters (see `shape_command`): the person's command is limited first, then the
floor's and the fence's pushes are added, then the result is limited again, then bounded
so the vehicle can still stop in time. Limiting only at the end would let a full dive
cancel the floor's push: the vehicle would settle deeper under the floor, where the push
equals the dive.

Braking bounds: a vehicle that reacts after `stop_reaction_s` and then brakes at `a`
stops within `d` from any speed up to `stop_speed_mps(d) = a (sqrt(t^2 + 2 d / a) - t)`.
So the climb is bounded by that speed for the distance to the ceiling, the descent by the
distance to `floor_margin_m` under the floor, and the outward horizontal speed by the
distance to the fence. Each limit is evaluated on what is known: an unknown altitude
stops vertical motion, an unknown position stops horizontal motion (the blind failsafe
then hovers; a NaN is never "inside").
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace
from enum import StrEnum

from flyer.config import CEILING_MARGIN_M, SafetyConfig  # the ceiling's push band (m)
from flyer.mapping.floor import floor_repulsion_mps
from flyer.messages import VelocityCommand

# The braking bounds aim to stand this far short of the ceiling, the fence and the
# floor's margin: the last metre is flown on a linear approach that a lagging vehicle
# overshoots by a little (tests/safety: the property test measures by how much).
STOP_SHORT_M = 1.0


class Fence(StrEnum):
    INSIDE = "inside"
    MARGIN = "margin"  # pushed back toward home / down
    BREACH = "breach"  # beyond the fence: hover
    UNKNOWN = "unknown"  # position or altitude unknown: that motion is stopped


@dataclass(frozen=True, slots=True)
class EnvelopeResult:
    cmd: VelocityCommand
    fence: Fence
    floor_push_mps: float
    fence_push_mps: float
    limited: bool  # a limit clipped the command
    braked: str | None = None  # the braking bound that cut it: ceiling | floor | fence


def stop_speed_mps(distance_m: float, accel_mps2: float, reaction_s: float) -> float:
    """The highest speed from which a vehicle that reacts after `reaction_s` and then
    brakes at `accel_mps2` still stops within `distance_m` (0 when there is no room)."""
    if not distance_m > 0.0:
        return 0.0
    a, t = accel_mps2, reaction_s
    return a * (math.sqrt(t * t + 2.0 * distance_m / a) - t)


def stop_distance_m(speed_mps: float, accel_mps2: float, reaction_s: float) -> float:
    """The inverse: how far a vehicle at `speed_mps` travels before it stands."""
    v = max(0.0, speed_mps)
    return v * reaction_s + v * v / (2.0 * accel_mps2)


def limit_command(cmd: VelocityCommand, cfg: SafetyConfig) -> tuple[VelocityCommand, bool]:
    """Clip horizontal speed, climb/descent and yaw rate to the configured limits."""
    vx, vy, vz, yaw = cmd.vx_mps, cmd.vy_mps, cmd.vz_up_mps, cmd.yaw_rate_rps
    if not (math.isfinite(vx) and math.isfinite(vy) and math.isfinite(vz) and math.isfinite(yaw)):
        return replace(cmd, vx_mps=0.0, vy_mps=0.0, vz_up_mps=0.0, yaw_rate_rps=0.0), True
    limited = False
    h = math.hypot(vx, vy)
    if h > cfg.max_speed_mps:
        scale = cfg.max_speed_mps / h
        vx, vy, limited = vx * scale, vy * scale, True
    if vz > cfg.max_climb_mps:
        vz, limited = cfg.max_climb_mps, True
    elif vz < -cfg.max_descent_mps:
        vz, limited = -cfg.max_descent_mps, True
    max_yaw = math.radians(cfg.max_yaw_rate_dps)
    if abs(yaw) > max_yaw:
        yaw, limited = math.copysign(max_yaw, yaw), True
    if not limited:
        return cmd, False
    return VelocityCommand(vx, vy, vz, yaw, cmd.t_s), True


def fence_push(
    north_m: float, east_m: float, alt_m: float, yaw_rad: float, cfg: SafetyConfig
) -> tuple[Fence, float, float, float]:
    """(state, push_x_mps, push_y_mps, push_z_up_mps) in the semi-body frame.

    Inside the fence less its margin: no push. In the margin: a velocity toward home
    growing with the depth into it (and down under the ceiling). Beyond: BREACH. Each
    limit on what is known: a known altitude above the ceiling is a breach whatever the
    position, a known position beyond the radius whatever the altitude or the heading.
    Position or altitude unknown (NaN), and no breach known: UNKNOWN.
    """
    alt_known = math.isfinite(alt_m)
    pos_known = math.isfinite(north_m) and math.isfinite(east_m)
    r = math.hypot(north_m, east_m) if pos_known else math.nan
    if (alt_known and alt_m > cfg.geofence_ceiling_m) or (pos_known and r > cfg.geofence_radius_m):
        return Fence.BREACH, 0.0, 0.0, 0.0
    state = Fence.INSIDE if alt_known and pos_known else Fence.UNKNOWN
    px = py = pz = 0.0
    inner = cfg.geofence_radius_m - cfg.geofence_margin_m
    if pos_known and r > inner and r > 0.0:
        if math.isfinite(yaw_rad):  # no heading: no frame to push in (braking stops it)
            push = min(cfg.geofence_gain_per_s * (r - inner), cfg.max_speed_mps)
            pn, pe = -north_m / r * push, -east_m / r * push  # toward home
            c, s = math.cos(yaw_rad), math.sin(yaw_rad)
            px, py = c * pn + s * pe, -s * pn + c * pe  # NED -> semi-body
        if state == Fence.INSIDE:
            state = Fence.MARGIN
    low = cfg.geofence_ceiling_m - CEILING_MARGIN_M
    if alt_known and alt_m > low:
        pz = -min(cfg.geofence_gain_per_s * (alt_m - low), cfg.max_descent_mps)
        if state == Fence.INSIDE:
            state = Fence.MARGIN
    return state, px, py, pz


def brake_command(
    cmd: VelocityCommand,
    north_m: float,
    east_m: float,
    alt_m: float,
    yaw_rad: float,
    cfg: SafetyConfig,
) -> tuple[VelocityCommand, str | None]:
    """Bound the command so the vehicle can still stop before the ceiling, the fence and
    `floor_margin_m` under the floor; unknown altitude or position stops that motion."""
    vx, vy, vz = cmd.vx_mps, cmd.vy_mps, cmd.vz_up_mps
    braked: str | None = None
    t = cfg.stop_reaction_s
    if math.isfinite(alt_m):
        a_v = cfg.vertical_accel_mps2
        up = stop_speed_mps(cfg.geofence_ceiling_m - STOP_SHORT_M - alt_m, a_v, t)
        floor_stop_m = cfg.floor_m - cfg.floor_margin_m + STOP_SHORT_M
        down = stop_speed_mps(alt_m - floor_stop_m, a_v, t)
        if vz > up:
            vz, braked = up, "ceiling"
        elif vz < -down:
            vz, braked = -down, "floor"
    elif vz != 0.0:
        vz, braked = 0.0, "altitude unknown"
    if math.isfinite(north_m) and math.isfinite(east_m):
        r = math.hypot(north_m, east_m)
        room_m = cfg.geofence_radius_m - STOP_SHORT_M - r
        allowed = stop_speed_mps(room_m, cfg.horizontal_accel_mps2, t)
        if math.isfinite(yaw_rad) and r > 0.0:
            # outward unit vector, NED -> semi-body
            c, s = math.cos(yaw_rad), math.sin(yaw_rad)
            on, oe = north_m / r, east_m / r
            ox, oy = c * on + s * oe, -s * on + c * oe
            outward = vx * ox + vy * oy
            if outward > allowed:
                cut = outward - allowed
                vx, vy, braked = vx - cut * ox, vy - cut * oy, braked or "fence"
        elif (vx or vy) and math.hypot(vx, vy) > allowed:
            # no heading: which way is out is unknown, so no more than is safe in any
            vx, vy, braked = 0.0, 0.0, braked or "fence"
    elif vx or vy:
        vx, vy, braked = 0.0, 0.0, braked or "position unknown"
    if braked is None:
        return cmd, None
    return VelocityCommand(vx, vy, vz, cmd.yaw_rate_rps, cmd.t_s), braked


def shape_command(
    cmd: VelocityCommand, north_m: float, east_m: float, relative_alt_m: float, yaw_rad: float,
    cfg: SafetyConfig, *, floor: bool = True,
) -> EnvelopeResult:  # fmt: skip
    """The person's command made safe: limit, add floor and fence pushes, limit again,
    brake. `floor=False` leaves out the floor's push (the climb-out climbs anyway)."""
    pushes = fence_push(north_m, east_m, relative_alt_m, yaw_rad, cfg)
    return shape_with_pushes(cmd, pushes, north_m, east_m, relative_alt_m, yaw_rad, cfg,
                             floor=floor)  # fmt: skip


def shape_with_pushes(
    cmd: VelocityCommand,
    pushes: tuple[Fence, float, float, float],
    north_m: float,
    east_m: float,
    relative_alt_m: float,
    yaw_rad: float,
    cfg: SafetyConfig,
    *,
    floor: bool = True,
) -> EnvelopeResult:
    """`shape_command` with this position's `fence_push` already known (the control tick
    computes it once, for its failsafes too)."""
    cmd, limited = limit_command(cmd, cfg)
    fence, px, py, pz = pushes
    if fence == Fence.BREACH:
        hover = VelocityCommand(0.0, 0.0, 0.0, 0.0, cmd.t_s)
        return EnvelopeResult(hover, fence, 0.0, 0.0, limited)
    push = (
        floor_repulsion_mps(relative_alt_m, cfg.floor_m, cfg.floor_gain_per_s, cfg.floor_max_mps)
        if floor
        else 0.0
    )
    if push or px or py or pz:
        pushed = VelocityCommand(
            cmd.vx_mps + px, cmd.vy_mps + py, cmd.vz_up_mps + push + pz, cmd.yaw_rate_rps, cmd.t_s
        )
        cmd, again = limit_command(pushed, cfg)
        limited = limited or again
    cmd, braked = brake_command(cmd, north_m, east_m, relative_alt_m, yaw_rad, cfg)
    return EnvelopeResult(cmd, fence, push, math.hypot(px, py, pz), limited, braked)
