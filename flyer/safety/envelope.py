"""The flight envelope: geofence and command limits, applied to every command.

Pure code. The altitude floor lives in flyer.mapping.floor (the paper's own safety
term); this module adds what a field day needs on top: a fence around home and hard
limits on speed, climb, descent and yaw rate, whatever the mapping computed.

Order matters (see `shape_command`): the person's command is limited first, then the
floor's and the fence's pushes are added, then the result is limited again. Limiting
only at the end would let a full dive cancel the floor's push: the vehicle would
settle deeper under the floor, where the push equals the dive.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace
from enum import StrEnum

from flyer.config import CEILING_MARGIN_M, SafetyConfig  # the ceiling's push band (m)
from flyer.mapping.floor import floor_repulsion_mps
from flyer.messages import VelocityCommand


class Fence(StrEnum):
    INSIDE = "inside"
    MARGIN = "margin"  # pushed back toward home / down
    BREACH = "breach"  # beyond the fence: hover


@dataclass(frozen=True, slots=True)
class EnvelopeResult:
    cmd: VelocityCommand
    fence: Fence
    floor_push_mps: float
    fence_push_mps: float
    limited: bool  # a limit clipped the command


def limit_command(cmd: VelocityCommand, cfg: SafetyConfig) -> tuple[VelocityCommand, bool]:
    """Clip horizontal speed, climb/descent and yaw rate to the configured limits."""
    vx, vy, vz, yaw = cmd.vx_mps, cmd.vy_mps, cmd.vz_up_mps, cmd.yaw_rate_rps
    if not all(math.isfinite(v) for v in (vx, vy, vz, yaw)):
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
    growing with the depth into it (and down under the ceiling). Beyond: BREACH.
    Unknown position (NaN): INSIDE, no push (the failsafes handle lost telemetry).
    """
    if not all(math.isfinite(v) for v in (north_m, east_m, alt_m, yaw_rad)):
        return Fence.INSIDE, 0.0, 0.0, 0.0
    r = math.hypot(north_m, east_m)
    if r > cfg.geofence_radius_m or alt_m > cfg.geofence_ceiling_m:
        return Fence.BREACH, 0.0, 0.0, 0.0
    state = Fence.INSIDE
    px = py = pz = 0.0
    inner = cfg.geofence_radius_m - cfg.geofence_margin_m
    if r > inner and r > 0.0:
        push = min(cfg.geofence_gain_per_s * (r - inner), cfg.max_speed_mps)
        pn, pe = -north_m / r * push, -east_m / r * push  # toward home
        c, s = math.cos(yaw_rad), math.sin(yaw_rad)
        px, py = c * pn + s * pe, -s * pn + c * pe  # NED -> semi-body
        state = Fence.MARGIN
    low = cfg.geofence_ceiling_m - CEILING_MARGIN_M
    if alt_m > low:
        pz = -min(cfg.geofence_gain_per_s * (alt_m - low), cfg.max_descent_mps)
        state = Fence.MARGIN
    return state, px, py, pz


def shape_command(
    cmd: VelocityCommand,
    north_m: float,
    east_m: float,
    relative_alt_m: float,
    yaw_rad: float,
    cfg: SafetyConfig,
) -> EnvelopeResult:
    """The person's command made safe: limit, add floor and fence pushes, limit again."""
    cmd, limited = limit_command(cmd, cfg)
    fence, px, py, pz = fence_push(north_m, east_m, relative_alt_m, yaw_rad, cfg)
    if fence == Fence.BREACH:
        hover = VelocityCommand(0.0, 0.0, 0.0, 0.0, cmd.t_s)
        return EnvelopeResult(hover, fence, 0.0, 0.0, limited)
    floor = floor_repulsion_mps(
        relative_alt_m, cfg.floor_m, cfg.floor_gain_per_s, cfg.floor_max_mps
    )
    if floor or px or py or pz:
        pushed = VelocityCommand(
            cmd.vx_mps + px, cmd.vy_mps + py, cmd.vz_up_mps + floor + pz, cmd.yaw_rate_rps, cmd.t_s
        )
        cmd, again = limit_command(pushed, cfg)
        limited = limited or again
    return EnvelopeResult(cmd, fence, floor, math.hypot(px, py, pz), limited)
