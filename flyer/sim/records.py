"""What the simulated vehicle records for the tests: frozen, slotted, units in the names."""

from __future__ import annotations

import math
from dataclasses import dataclass


@dataclass(frozen=True, slots=True)
class SetpointRecord:
    """One SET_POSITION_TARGET_LOCAL_NED as received, and what the vehicle made of it.

    `obeyed`: taken as the GUIDED target (on the ground that target cannot move the
    vehicle). `outcome`: ok | on_ground | takeoff_aborted | takeoff_interrupted |
    not_guided | bad_frame | bad_type_mask | non_finite | wrong_target.
    """

    t_rx_s: float  # monotonic receive time
    frame: int
    type_mask: int
    vx_mps: float
    vy_mps: float
    vz_mps: float  # down positive, in every accepted frame
    yaw_rate_rps: float
    x_m: float
    y_m: float
    z_m: float
    yaw_rad: float
    custom_mode: int  # the vehicle's mode when it arrived
    obeyed: bool
    outcome: str
    altitude_m: float = math.nan  # where the vehicle really was when it arrived


@dataclass(frozen=True, slots=True)
class CommandRecord:
    """A command received (COMMAND_LONG, COMMAND_INT or SET_MODE) and the result sent."""

    t_rx_s: float
    via: str  # "COMMAND_LONG" | "COMMAND_INT" | "SET_MODE"
    command: int  # MAV_CMD_*; 11 (the SET_MODE message id) for SET_MODE, as ArduPilot acks it
    params: tuple[float, ...]  # param1..param7; COMMAND_INT: param1..4, x, y, z
    result: int  # MAV_RESULT_*
    source_system: int
    source_component: int


@dataclass(frozen=True, slots=True)
class GimbalRecord:
    """A gimbal command received. NaN where the command does not carry the value."""

    t_rx_s: float
    via: str  # "GIMBAL_MANAGER_SET_PITCHYAW" | "DO_GIMBAL_MANAGER_PITCHYAW" |
    #           "DO_MOUNT_CONTROL" | "MOUNT_CONTROL"
    pitch_rad: float
    roll_rad: float
    yaw_rad: float
    pitch_rate_rps: float
    yaw_rate_rps: float
    flags: int  # GIMBAL_MANAGER_FLAGS; 0 for the mount paths
    mount_mode: int  # MAV_MOUNT_MODE for DO_MOUNT_CONTROL, else -1


@dataclass(frozen=True, slots=True)
class StatusTextRecord:
    """A STATUSTEXT the vehicle sent (or would have, if the link was paused)."""

    t_s: float
    severity: int
    text: str


@dataclass(frozen=True, slots=True)
class TruthSample:
    """Where the simulated vehicle really is (NED about home, down positive)."""

    t_s: float
    north_m: float
    east_m: float
    down_m: float
    altitude_m: float
    vn_mps: float
    ve_mps: float
    vd_mps: float
    roll_rad: float
    pitch_rad: float
    yaw_rad: float
    yaw_rate_rps: float
    armed: bool
    landed: bool
    custom_mode: int
    distance_m: float  # path length flown since start
