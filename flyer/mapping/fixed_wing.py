"""Fixed-wing attitude -> quadcopter velocity (paper Appendix A, eq. 7 typo fixed).

Output is the paper's semi-body frame: the earth frame rotated by the vehicle's yaw,
x forward, y right, z UP. The MAVLink (z down) conversion is the caller's.
"""

from __future__ import annotations

import math

from flyer.config import G_MPS2, MAX_CLIMB_SHARE, MAX_TURN_ARG_RAD, ControllerConfig
from flyer.messages import AttitudeRef, VelocityCommand

# MAX_CLIMB_SHARE (|vz| <= 0.95 v, so eq. 8 stays real) and MAX_TURN_ARG_RAD (the
# outer tan of eq. 5 below 0.98 pi/2) live in flyer.config, whose validators use them.
# Bank and pitch can never reach 90 deg, whatever the bounds given.
_MAX_ANGLE_RAD = math.radians(89.0)
_MAX_PITCH_FOR_CLIMB_RAD = math.atan(MAX_CLIMB_SHARE)

_HOVER = (0.0, 0.0, 0.0, 0.0)


def _finite_or_zero(x: float) -> float:
    return x if math.isfinite(x) else 0.0


def _bound(limit: float) -> float:
    # A non-finite or negative bound means "no authority", not "no bound".
    return min(abs(limit), _MAX_ANGLE_RAD) if math.isfinite(limit) else 0.0


def fixed_wing_components(
    roll_rad: float,
    pitch_rad: float,
    speed_mps: float,
    yaw_gain: float,
    max_bank_rad: float,
    max_pitch_rad: float,
    turn_speed_mps: float | None = None,
) -> tuple[float, float, float, float]:
    """(vx_mps, vy_mps, vz_up_mps, yaw_rate_rps): the plain-float core.

    NaN/inf attitude is flown as level. An unusable speed or gain (not finite, <= 0)
    gives a hover: no motion is safer than a guessed one. `turn_speed_mps`: the speed the
    vehicle really flies (flyer.mapping.sustained), for eq. 5's turn (yaw rate
    g tan(phi) / turn speed, so the turn it flies is coordinated); the command keeps
    the length `speed_mps`. None, or unusable: `speed_mps`, as the paper.
    """
    v = speed_mps
    k = yaw_gain
    if not (math.isfinite(v) and v > 0.0 and math.isfinite(k) and k > 0.0):
        return _HOVER
    max_pitch = min(_bound(max_pitch_rad), _MAX_PITCH_FOR_CLIMB_RAD)
    theta = max(-max_pitch, min(max_pitch, _finite_or_zero(pitch_rad)))
    max_bank = _bound(max_bank_rad)
    phi = max(-max_bank, min(max_bank, _finite_or_zero(roll_rad)))

    climb_share = math.tan(theta)  # vz / v, |.| <= 0.95 by the pitch bound
    vz = climb_share * v  # (1)
    v_h = v * math.sqrt(1.0 - climb_share * climb_share)  # sqrt(v^2 - vz^2), no overflow
    v_turn = v
    if turn_speed_mps is not None and math.isfinite(turn_speed_mps) and turn_speed_mps > 0.0:
        v_turn = min(v, turn_speed_mps)
    arg = math.tan(phi) * G_MPS2 / v_turn / k  # two divisions: v * k could underflow to 0
    arg = max(-MAX_TURN_ARG_RAD, min(MAX_TURN_ARG_RAD, arg))
    a = math.tan(arg)  # (5): vy / vx
    vy = v_h * a / math.sqrt(1.0 + a * a)  # (7) with the typo fixed: sqrt(1 + A^2)
    side_share = vy / v
    # (8), scaled by v so that no square overflows
    vx = v * math.sqrt(max(0.0, 1.0 - side_share * side_share - climb_share * climb_share))
    yaw_rate = k * math.atan2(vy, vx)  # (4): g tan(phi) / v_turn while unbounded
    return vx, vy, vz, yaw_rate


def fixed_wing_velocity(
    roll_rad: float,
    pitch_rad: float,
    speed_mps: float,
    yaw_gain: float,
    max_bank_rad: float,
    max_pitch_rad: float,
    t_s: float,
    turn_speed_mps: float | None = None,
) -> VelocityCommand:
    """Appendix A as a VelocityCommand (semi-body frame, z up)."""
    vx, vy, vz, yaw_rate = fixed_wing_components(
        roll_rad, pitch_rad, speed_mps, yaw_gain, max_bank_rad, max_pitch_rad, turn_speed_mps
    )
    return VelocityCommand(vx, vy, vz, yaw_rate, t_s)


def velocity_for(ref: AttitudeRef, cfg: ControllerConfig) -> VelocityCommand:
    """The velocity command for an attitude reference, with the config's constants."""
    return fixed_wing_velocity(
        ref.roll_rad,
        ref.pitch_rad,
        cfg.speed_mps,
        cfg.yaw_gain,
        math.radians(cfg.max_bank_deg),
        math.radians(cfg.max_pitch_deg),
        ref.t_s,
    )
