"""Drone -> person: fixed-wing-like attitude for the platform, fan, and camera gimbal.

The inverse view of Appendix A (design section 2): from the measured velocity and yaw
rate, the roll a fixed-wing would need for that turn (eq. 3 with R = v / yawrate) and
its flight-path angle. Pure code: time comes in as arguments.
"""

from __future__ import annotations

import math

from flyer.config import G_MPS2, FanConfig, GimbalConfig, PlatformConfig
from flyer.mapping.hands import clamp_dt_s
from flyer.messages import FeedbackFrame, GimbalCommand, VehicleState

MAX_FEEDBACK_SPEED_MPS = 1e6


def _finite_or_zero(x: float) -> float:
    return x if math.isfinite(x) else 0.0


def _clip(x: float, lo: float, hi: float) -> float:
    return max(lo, min(hi, x))


def feedback_attitude(
    vn_mps: float, ve_mps: float, vd_mps: float, yaw_rate_rps: float
) -> tuple[float, float]:
    """(roll_rad, pitch_rad) of a fixed-wing flying this velocity and yaw rate.

    Roll positive = turning right; pitch positive = climbing. NaN/inf inputs count as 0.
    """
    vn = _finite_or_zero(vn_mps)
    ve = _finite_or_zero(ve_mps)
    climb = -_finite_or_zero(vd_mps)
    yaw_rate = _finite_or_zero(yaw_rate_rps)
    # a speed of 1e308 (no vehicle, but a pure function takes any float) overflows the
    # hypot to inf and inf * 0 to NaN: bound it far beyond any flight first
    v_h = min(math.hypot(vn, ve), MAX_FEEDBACK_SPEED_MPS)
    roll = math.atan(v_h * yaw_rate / G_MPS2)  # tan(phi) = v^2 / (R g), R = v / yawrate
    pitch = math.atan2(climb, v_h)
    return roll, pitch


def ned_to_semi_body(vn_mps: float, ve_mps: float, yaw_rad: float) -> tuple[float, float]:
    """(vx_mps forward, vy_mps right) of a north/east velocity, yaw from north clockwise."""
    c, s = math.cos(yaw_rad), math.sin(yaw_rad)
    return vn_mps * c + ve_mps * s, -vn_mps * s + ve_mps * c


def semi_body_to_ned(vx_mps: float, vy_mps: float, yaw_rad: float) -> tuple[float, float]:
    """(vn_mps, ve_mps) of a semi-body (forward, right) velocity: the inverse rotation."""
    c, s = math.cos(yaw_rad), math.sin(yaw_rad)
    return vx_mps * c - vy_mps * s, vx_mps * s + vy_mps * c


class PlatformFeedback:
    """Platform attitude and fan duty from the vehicle state, within the platform's limits.

    The output moves at most `max_rate_dps` per second: the platform never jerks, not
    even when telemetry dies and it eases back to level.
    """

    def __init__(self, cfg_platform: PlatformConfig, cfg_fan: FanConfig) -> None:
        self._max_roll_rad = math.radians(cfg_platform.max_roll_deg)
        self._max_pitch_rad = math.radians(cfg_platform.max_pitch_deg)
        self._max_rate_rps = math.radians(cfg_platform.max_rate_dps)
        self._full_speed_mps = cfg_fan.full_speed_mps
        self.roll_rad = 0.0
        self.pitch_rad = 0.0

    def _towards(self, current: float, target: float, max_step: float) -> float:
        return current + _clip(target - current, -max_step, max_step)

    def update(
        self, state: VehicleState | None, healthy: bool, now_s: float, dt_s: float
    ) -> FeedbackFrame:
        max_step = self._max_rate_rps * clamp_dt_s(dt_s)
        if state is None or not healthy:
            target_roll = target_pitch = 0.0
            fan = 0.0
        else:
            roll, pitch = feedback_attitude(
                state.vn_mps, state.ve_mps, state.vd_mps, state.yaw_rate_rps
            )
            target_roll = _clip(roll, -self._max_roll_rad, self._max_roll_rad)
            target_pitch = _clip(pitch, -self._max_pitch_rad, self._max_pitch_rad)
            speed = math.hypot(
                _finite_or_zero(state.vn_mps),
                _finite_or_zero(state.ve_mps),
                _finite_or_zero(state.vd_mps),
            )
            fan = _clip(speed / self._full_speed_mps, 0.0, 1.0)
        self.roll_rad = self._towards(self.roll_rad, target_roll, max_step)
        self.pitch_rad = self._towards(self.pitch_rad, target_pitch, max_step)
        return FeedbackFrame(self.roll_rad, self.pitch_rad, fan, now_s)

    def reset(self) -> None:
        """Forget the platform's pose: use only when it is known to be level."""
        self.roll_rad = self.pitch_rad = 0.0


def gimbal_base(vx_body_mps: float, vy_body_mps: float, vz_up_mps: float) -> tuple[float, float]:
    """(pitch_rad, yaw_rad) that point the camera along the velocity vector.

    Pitch is the flight-path angle, yaw the sideslip relative to the nose: "as if it was
    mounted on a fixed-wing drone". NaN/inf components count as 0.
    """
    vx = _finite_or_zero(vx_body_mps)
    vy = _finite_or_zero(vy_body_mps)
    vz = _finite_or_zero(vz_up_mps)
    return math.atan2(vz, math.hypot(vx, vy)), math.atan2(vy, vx)


GIMBAL_MIN_SPEED_MPS = 1.0  # slower, the velocity's direction is noise: the aim holds


def gimbal_base_yaw(
    prev_rad: float, vx_body_mps: float, vy_body_mps: float, limit_rad: float,
    min_speed_mps: float = GIMBAL_MIN_SPEED_MPS,
) -> float:  # fmt: skip
    """The base yaw, continuous: the sideslip `atan2(vy, vx)` while it is within the
    gimbal's +-`limit_rad`; beyond (the velocity behind the nose, as when the fence pushes
    the vehicle back) it stays at the limit on the side it was, instead of following the
    sign of vy, which flips the camera from side to side as vy crosses zero. Held while
    the horizontal speed is under `min_speed_mps` (a hover has no direction)."""
    vx, vy = _finite_or_zero(vx_body_mps), _finite_or_zero(vy_body_mps)
    prev = _finite_or_zero(prev_rad)
    if math.hypot(vx, vy) < min_speed_mps:
        return prev
    yaw = math.atan2(vy, vx)
    if abs(yaw) <= limit_rad:
        return yaw
    side = math.copysign(1.0, prev) if prev != 0.0 else math.copysign(1.0, yaw)
    return side * limit_rad


def _wrap_pi(angle_rad: float) -> float:
    return math.remainder(angle_rad, math.tau)


def gimbal_command(
    base: tuple[float, float],
    head_pitch_rad: float,
    head_yaw_rad: float,
    cfg: GimbalConfig,
    t_s: float,
) -> GimbalCommand:
    """Base (velocity vector) plus where the person looks, clipped to the gimbal's range."""
    base_pitch, base_yaw = base
    pitch = _finite_or_zero(base_pitch) + _finite_or_zero(head_pitch_rad)
    # Wrap each term first: two huge finite angles could sum to inf.
    yaw = _wrap_pi(_wrap_pi(_finite_or_zero(base_yaw)) + _wrap_pi(_finite_or_zero(head_yaw_rad)))
    yaw_limit = math.radians(cfg.yaw_limit_deg)
    return GimbalCommand(
        _clip(pitch, math.radians(cfg.pitch_min_deg), math.radians(cfg.pitch_max_deg)),
        _clip(yaw, -yaw_limit, yaw_limit),
        t_s,
    )
