"""The vehicle's kinematic limits: which parameters hold them, in which units.

ArduCopter's GUIDED velocity control takes its limits from the waypoint navigator
(ArduCopter/mode_guided.cpp: `set_max_speed_accel_NE_cm(wp_nav->get_default_speed_NE_cms(),
wp_nav->get_wp_acceleration_cmss())`, and the vertical ones from WPNAV_SPEED_UP/DN);
AC_PosControl limits the acceleration further to g tan(ANGLE_MAX); AC_AttitudeControl
slews the yaw target at ATC_SLEW_YAW; GUID_TIMEOUT stops a vehicle whose setpoints stop.
PX4's multicopter position controller: MPC_XY_VEL_MAX, MPC_ACC_HOR_MAX, MPC_TILTMAX_AIR,
MPC_Z_VEL_MAX_UP/DN; an offboard yaw-rate setpoint is limited by MC_YAWRATE_MAX
(mc_att_control_main.cpp `setRateLimit`; MPC_YAWRAUTO_MAX is for the auto modes, GotoControl
and the flight tasks), and COM_OF_LOSS_T is its setpoint timeout.
"""

from __future__ import annotations

import math
from dataclasses import fields

from flyer.config import Config
from flyer.messages import Limit, VehicleLimits

CDEG_PER_RAD = 100.0 * 180.0 / math.pi
DEG_PER_RAD = 180.0 / math.pi

# VehicleLimits field -> (parameter, its units per SI unit)
ARDUPILOT: dict[str, tuple[str, float]] = {
    "max_speed_mps": ("WPNAV_SPEED", 100.0),  # cm/s
    "max_accel_mps2": ("WPNAV_ACCEL", 100.0),  # cm/s^2
    "max_lean_rad": ("ANGLE_MAX", CDEG_PER_RAD),  # cdeg
    "max_climb_mps": ("WPNAV_SPEED_UP", 100.0),  # cm/s
    "max_descent_mps": ("WPNAV_SPEED_DN", 100.0),  # cm/s
    "max_yaw_rate_rps": ("ATC_SLEW_YAW", CDEG_PER_RAD),  # cdeg/s
    "setpoint_timeout_s": ("GUID_TIMEOUT", 1.0),  # s
    "max_jerk_mps3": ("PSC_JERK_XY", 1.0),  # m/s^3 (AC_PosControl's shaping)
}
PX4: dict[str, tuple[str, float]] = {
    "max_speed_mps": ("MPC_XY_VEL_MAX", 1.0),  # m/s
    "max_accel_mps2": ("MPC_ACC_HOR_MAX", 1.0),  # m/s^2
    "max_lean_rad": ("MPC_TILTMAX_AIR", DEG_PER_RAD),  # deg
    "max_climb_mps": ("MPC_Z_VEL_MAX_UP", 1.0),  # m/s
    "max_descent_mps": ("MPC_Z_VEL_MAX_DN", 1.0),  # m/s
    "max_yaw_rate_rps": ("MC_YAWRATE_MAX", DEG_PER_RAD),  # deg/s
    "setpoint_timeout_s": ("COM_OF_LOSS_T", 1.0),  # s
}

FIELDS = tuple(f.name for f in fields(VehicleLimits))


def limit_params(autopilot: str) -> dict[str, tuple[str, float]]:
    return PX4 if autopilot == "px4" else ARDUPILOT


def config_limits(cfg: Config) -> VehicleLimits:
    """The config's own limits (safety.*): what flyer flies within whatever the vehicle
    says. The config has no acceleration or lean limit of its own: inf."""
    s = cfg.safety
    none = Limit(math.inf, "config: none")

    def key(name: str, value: float, per_si: float = 1.0) -> Limit:
        return Limit(value / per_si, f"config safety.{name}={value:g}", f"safety.{name}", per_si)

    return VehicleLimits(
        max_speed_mps=key("max_speed_mps", s.max_speed_mps),
        max_accel_mps2=none,
        max_lean_rad=none,
        max_climb_mps=key("max_climb_mps", s.max_climb_mps),
        max_descent_mps=key("max_descent_mps", s.max_descent_mps),
        max_yaw_rate_rps=key("max_yaw_rate_dps", s.max_yaw_rate_dps, DEG_PER_RAD),
        setpoint_timeout_s=none,
        max_jerk_mps3=none,
    )


def vehicle_limits(
    autopilot: str, values: dict[str, float], fallback: VehicleLimits
) -> tuple[VehicleLimits, list[str]]:
    """The vehicle's limits from its parameter values (in the parameters' units), and the
    names it did not answer or answered with an unusable value (those take `fallback`'s)."""
    out: dict[str, Limit] = {}
    missing = []
    for name in FIELDS:
        entry = limit_params(autopilot).get(name)
        if entry is None:  # the autopilot has no such limit (PX4 offboard: no jerk)
            out[name] = getattr(fallback, name)
            continue
        param, per_si = entry
        raw = values.get(param)
        # a limit is a positive finite number; 0 or less would mean "cannot move"
        # (or, for some, "disabled"): not a bound flyer can fly within
        if raw is None or not math.isfinite(raw) or raw <= 0:
            missing.append(param if raw is None else f"{param}={raw:g}")
            out[name] = getattr(fallback, name)
            continue
        out[name] = Limit(raw / per_si, f"{param}={raw:g}", param, per_si)
    return VehicleLimits(**out), missing


def limits_dict(limits: VehicleLimits) -> dict[str, dict[str, object]]:
    """For the summary and the flight folder: each limit's SI value and its origin."""
    out: dict[str, dict[str, object]] = {}
    for name in FIELDS:
        limit: Limit = getattr(limits, name)
        value = round(limit.value, 4) if math.isfinite(limit.value) else None
        out[name] = {"value": value, "source": limit.source}
    return out
