"""Typed messages passed between flyer's tasks.

Every message is a frozen, slotted dataclass with units in its field names and a
monotonic timestamp `t_s` (seconds of `time.monotonic()`, read once per tick or per
received frame). Frames: the paper's semi-body frame is x forward, y right, z UP;
MAVLink's BODY_NED is x forward, y right, z DOWN. Names say which (`vz_up_mps`,
`vd_mps`).
"""

from __future__ import annotations

import math
from dataclasses import dataclass


@dataclass(frozen=True, slots=True)
class PaddleSample:
    """The person's hands: paddle tilt angles, positive = leading edge up."""

    left_deg: float
    right_deg: float
    t_s: float


@dataclass(frozen=True, slots=True)
class AttitudeRef:
    """Desired fixed-wing attitude. Roll positive = right wing down (turn right)."""

    roll_rad: float
    pitch_rad: float
    t_s: float


@dataclass(frozen=True, slots=True)
class VelocityCommand:
    """Quadcopter command in the semi-body frame (earth frame rotated by yaw), z up."""

    vx_mps: float
    vy_mps: float
    vz_up_mps: float
    yaw_rate_rps: float
    t_s: float

    @property
    def speed_mps(self) -> float:
        return float((self.vx_mps**2 + self.vy_mps**2 + self.vz_up_mps**2) ** 0.5)


@dataclass(frozen=True, slots=True)
class VehicleState:
    """What the vehicle last told us. NaN means "not reported yet". North, east and down
    are relative to home (HOME_POSITION), not to the EKF origin of LOCAL_POSITION_NED."""

    t_s: float
    heartbeat_t_s: float
    custom_mode: int
    mode_name: str
    armed: bool
    landed: bool  # from EXTENDED_SYS_STATE, or altitude when that is absent
    roll_rad: float
    pitch_rad: float
    yaw_rad: float
    yaw_rate_rps: float
    north_m: float
    east_m: float
    down_m: float
    vn_mps: float
    ve_mps: float
    vd_mps: float
    relative_alt_m: float
    groundspeed_mps: float
    # when each kind was last accepted (monotonic s; -inf: never): its age decides
    # whether the floor, the fence and the feedback may use it
    attitude_t_s: float = -math.inf
    position_t_s: float = -math.inf  # north_m, east_m: relative to home
    altitude_t_s: float = -math.inf  # relative_alt_m, down_m
    velocity_t_s: float = -math.inf


@dataclass(frozen=True, slots=True)
class FeedbackFrame:
    """What the person feels: platform attitude setpoint and fan duty (0..1)."""

    platform_roll_rad: float
    platform_pitch_rad: float
    fan_duty: float
    t_s: float


@dataclass(frozen=True, slots=True)
class GimbalCommand:
    """Camera gimbal setpoint relative to the quad's nose: pitch up positive, yaw right."""

    pitch_rad: float
    yaw_rad: float
    t_s: float


@dataclass(frozen=True, slots=True)
class HeadPose:
    """Where the person looks, relative to straight ahead (recentred): yaw right positive,
    pitch up positive, roll right ear down positive."""

    yaw_rad: float
    pitch_rad: float
    roll_rad: float
    t_s: float


@dataclass(frozen=True, slots=True)
class Limit:
    """One kinematic limit in SI units (those of the field holding it), and its origin.

    `knob` is what to change to move it: the vehicle's parameter (WPNAV_ACCEL) or the
    config key (safety.max_speed_mps); `per_si` converts SI to the knob's units (cm/s per
    m/s: 100). `value` inf means no bound is known.
    """

    value: float
    source: str  # "WPNAV_ACCEL=250" (what the vehicle said) or "config safety.max_speed_mps"
    knob: str = ""
    per_si: float = 1.0


@dataclass(frozen=True, slots=True)
class VehicleLimits:
    """What the vehicle's own controller lets a velocity setpoint do (SI units)."""

    max_speed_mps: Limit  # horizontal
    max_accel_mps2: Limit  # horizontal, the whole vector
    max_lean_rad: Limit
    max_climb_mps: Limit
    max_descent_mps: Limit
    max_yaw_rate_rps: Limit
    setpoint_timeout_s: Limit  # ArduPilot GUID_TIMEOUT; inf where not known
    # horizontal jerk of the vehicle's shaping (ArduPilot PSC_JERK_XY; PX4's offboard
    # velocity path has none): a steady turn needs a jerk of a * yaw rate
    max_jerk_mps3: Limit = Limit(float("inf"), "none known")
