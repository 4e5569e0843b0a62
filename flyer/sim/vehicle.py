"""A simulated ArduPilot Copter speaking MAVLink over a real socket.

The embedded default vehicle (flyer flies it with no hardware), the tests' mocked MAVLink
endpoint, and a stand-alone target for MAVProxy or QGroundControl (`flyer sim-vehicle
--link tcpin:127.0.0.1:5760`). The physics are the pure `QuadDynamics`; this module is
the shell around it: one `MavlinkEndpoint`, a physics tick on absolute deadlines of the
monotonic clock, telemetry streamed from that tick, and Copter's rules for modes,
arming, takeoff and GUIDED setpoints, as ArduCopter 4.x applies them:

- the estimator is not ready for `SimConfig.ekf_ready_s` after boot: arming is refused
  with MAV_RESULT_FAILED and a "PreArm: ..." STATUSTEXT (every time);
- for `SimConfig.takeoff_refuse_s` after arming, MAV_CMD_NAV_TAKEOFF is refused with
  MAV_RESULT_FAILED and no text (what a real autopilot does while its motors spool up);
- armed on the ground and not taking off for `auto_disarm_s` (DISARM_DELAY, 10 s) it
  disarms by itself;
- SET_POSITION_TARGET_LOCAL_NED only in GUIDED; BODY frames rotate vx, vy by yaw only;
  an unsupported frame, a bad type_mask or a non-finite value stops the vehicle; no
  setpoint for `guid_timeout_s` (GUID_TIMEOUT, 3 s) in velocity control stops it; a
  setpoint while armed and still on the ground in GUIDED switches to velocity control,
  which keeps a landed vehicle on the ground: a takeoff in its spool-up is aborted
  (counted in `takeoff_aborted_by_setpoint`).

Everything received is hostile: undecodable bytes are counted by the endpoint
(`link_stats.bad_packets`), a message the handlers cannot use is counted in `rejected`;
nothing raises out of a handler. Records for tests are bounded deques.
"""

from __future__ import annotations

import asyncio
import math
import time
from collections import Counter, deque
from collections.abc import Callable, Mapping
from dataclasses import dataclass
from enum import IntEnum
from typing import Any

import structlog
from pymavlink.dialects.v20 import ardupilotmega as mavlink2

from flyer.config import SimConfig
from flyer.link.mavlink import LinkStats, MavlinkEndpoint, MAVLinkMessage
from flyer.link.url import LinkUrl
from flyer.sim.dynamics import Guidance, QuadDynamics, QuadState
from flyer.sim.params import ParamProtocol, ParamStore

log = structlog.get_logger("flyer.sim")

# ArduPilot's LATLON_TO_M: metres per 1e-7 degree of latitude (flat earth about home).
_LATLON_TO_M = 0.011131884502145034

FORCE_ARM_MAGIC = 2989.0  # param2 of MAV_CMD_COMPONENT_ARM_DISARM: arm without checks
FORCE_DISARM_MAGIC = 21196.0  # param2: disarm even in the air

# SET_POSITION_TARGET_*.type_mask groups, tested as ArduCopter does: any bit set = ignore.
_POS_IGNORE = 0x007
_VEL_IGNORE = 0x038
_YAW_IGNORE = 0x400
_YAW_RATE_IGNORE = 0x800

ACCEPTED_FRAMES = frozenset(
    {
        mavlink2.MAV_FRAME_LOCAL_NED,
        mavlink2.MAV_FRAME_LOCAL_OFFSET_NED,
        mavlink2.MAV_FRAME_BODY_NED,
        mavlink2.MAV_FRAME_BODY_OFFSET_NED,
    }
)
_BODY_FRAMES = frozenset({mavlink2.MAV_FRAME_BODY_NED, mavlink2.MAV_FRAME_BODY_OFFSET_NED})
_RELATIVE_POSITION_FRAMES = frozenset(
    {
        mavlink2.MAV_FRAME_LOCAL_OFFSET_NED,
        mavlink2.MAV_FRAME_BODY_NED,
        mavlink2.MAV_FRAME_BODY_OFFSET_NED,
    }
)

EKF_HEALTHY_FLAGS = (
    mavlink2.EKF_ATTITUDE
    | mavlink2.EKF_VELOCITY_HORIZ
    | mavlink2.EKF_VELOCITY_VERT
    | mavlink2.EKF_POS_HORIZ_REL
    | mavlink2.EKF_POS_HORIZ_ABS
    | mavlink2.EKF_POS_VERT_ABS
    | mavlink2.EKF_PRED_POS_HORIZ_REL
    | mavlink2.EKF_PRED_POS_HORIZ_ABS
)  # 831: what a healthy ArduPilot EKF3 reports without a rangefinder

_SENSORS = (
    mavlink2.MAV_SYS_STATUS_SENSOR_3D_GYRO
    | mavlink2.MAV_SYS_STATUS_SENSOR_3D_ACCEL
    | mavlink2.MAV_SYS_STATUS_SENSOR_3D_MAG
    | mavlink2.MAV_SYS_STATUS_SENSOR_ABSOLUTE_PRESSURE
    | mavlink2.MAV_SYS_STATUS_SENSOR_GPS
    | mavlink2.MAV_SYS_STATUS_SENSOR_ANGULAR_RATE_CONTROL
    | mavlink2.MAV_SYS_STATUS_SENSOR_ATTITUDE_STABILIZATION
    | mavlink2.MAV_SYS_STATUS_SENSOR_YAW_POSITION
    | mavlink2.MAV_SYS_STATUS_SENSOR_Z_ALTITUDE_CONTROL
    | mavlink2.MAV_SYS_STATUS_SENSOR_XY_POSITION_CONTROL
    | mavlink2.MAV_SYS_STATUS_SENSOR_MOTOR_OUTPUTS
    | mavlink2.MAV_SYS_STATUS_SENSOR_RC_RECEIVER
    | mavlink2.MAV_SYS_STATUS_AHRS
    | mavlink2.MAV_SYS_STATUS_LOGGING
    | mavlink2.MAV_SYS_STATUS_SENSOR_BATTERY
    | mavlink2.MAV_SYS_STATUS_PREARM_CHECK
)


class CopterMode(IntEnum):
    """ArduCopter's custom_mode numbers (the subset this vehicle flies)."""

    STABILIZE = 0
    ACRO = 1
    ALT_HOLD = 2
    AUTO = 3
    GUIDED = 4
    LOITER = 5
    RTL = 6
    LAND = 9
    POSHOLD = 16
    BRAKE = 17


ARMABLE_MODES = frozenset(
    {
        CopterMode.STABILIZE,
        CopterMode.ACRO,
        CopterMode.ALT_HOLD,
        CopterMode.GUIDED,
        CopterMode.LOITER,
        CopterMode.POSHOLD,
    }
)
# Modes that set MAV_MODE_FLAG_GUIDED_ENABLED and need a position estimate once armed.
_NAV_MODES = frozenset(
    {
        CopterMode.AUTO,
        CopterMode.GUIDED,
        CopterMode.LOITER,
        CopterMode.RTL,
        CopterMode.POSHOLD,
        CopterMode.BRAKE,
    }
)

# Telemetry the vehicle streams before anyone asks (Hz), by MAVLink message id.
DEFAULT_RATES_HZ: Mapping[int, float] = {
    mavlink2.MAVLINK_MSG_ID_HEARTBEAT: 1.0,
    mavlink2.MAVLINK_MSG_ID_ATTITUDE: 4.0,
    mavlink2.MAVLINK_MSG_ID_LOCAL_POSITION_NED: 4.0,
    mavlink2.MAVLINK_MSG_ID_GLOBAL_POSITION_INT: 4.0,
    mavlink2.MAVLINK_MSG_ID_VFR_HUD: 4.0,
    mavlink2.MAVLINK_MSG_ID_SYS_STATUS: 1.0,
    mavlink2.MAVLINK_MSG_ID_EKF_STATUS_REPORT: 1.0,
    mavlink2.MAVLINK_MSG_ID_EXTENDED_SYS_STATE: 2.0,
}

# REQUEST_DATA_STREAM groups, as ArduPilot files these messages.
DATA_STREAM_GROUPS: Mapping[int, tuple[int, ...]] = {
    mavlink2.MAV_DATA_STREAM_EXTENDED_STATUS: (
        mavlink2.MAVLINK_MSG_ID_SYS_STATUS,
        mavlink2.MAVLINK_MSG_ID_GPS_RAW_INT,
        mavlink2.MAVLINK_MSG_ID_EXTENDED_SYS_STATE,
    ),
    mavlink2.MAV_DATA_STREAM_POSITION: (
        mavlink2.MAVLINK_MSG_ID_GLOBAL_POSITION_INT,
        mavlink2.MAVLINK_MSG_ID_LOCAL_POSITION_NED,
    ),
    mavlink2.MAV_DATA_STREAM_EXTRA1: (mavlink2.MAVLINK_MSG_ID_ATTITUDE,),
    mavlink2.MAV_DATA_STREAM_EXTRA2: (mavlink2.MAVLINK_MSG_ID_VFR_HUD,),
    mavlink2.MAV_DATA_STREAM_EXTRA3: (mavlink2.MAVLINK_MSG_ID_EKF_STATUS_REPORT,),
}


# ------------------------------------------------------------------ records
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


def _finite(*values: float) -> bool:
    return all(math.isfinite(v) for v in values)


def _clamp_int(value: float, low: int, high: int) -> int:
    if not math.isfinite(value):
        return 0
    return max(low, min(high, round(value)))


def _i16(value: float) -> int:
    return _clamp_int(value, -32768, 32767)


def _cdeg_360(angle_rad: float) -> int:
    """Heading in centidegrees, 0..35999."""
    return _clamp_int(math.degrees(angle_rad) * 100.0, -10**9, 10**9) % 36000


class SimVehicle:
    """A simulated ArduCopter on `link_url` (listen with udpin/tcpin, or udpout/tcp to a GCS).

    `await run()` until cancelled; `ready` is set (and `local_port` valid) once the
    endpoint is bound. Extra parameters not (yet) in `SimConfig` are keyword arguments.
    """

    def __init__(
        self,
        cfg: SimConfig,
        link_url: LinkUrl,
        *,
        system_id: int = 1,
        component_id: int = 1,
        physics_hz: float = 100.0,
        params: Mapping[str, float] | None = None,
        auto_disarm_s: float | None = None,
        guid_timeout_s: float | None = None,
        spool_up_s: float = 0.25,
        max_horizontal_mps: float = 20.0,
        max_climb_mps: float = 6.0,
        max_descent_mps: float = 5.0,
        rtl_alt_m: float | None = None,
        rtl_speed_mps: float | None = None,
        land_speed_mps: float | None = None,
        land_speed_high_mps: float | None = None,
        reboot_s: float = 3.0,
        telemetry_rates_hz: Mapping[int, float] | None = None,
        track_hz: float = 10.0,
        record_maxlen: int = 100_000,
        name: str = "sim-vehicle",
    ) -> None:
        if physics_hz <= 0 or not math.isfinite(physics_hz):
            raise ValueError(f"physics_hz must be positive, got {physics_hz!r}")
        self.cfg = cfg
        self.link_url = link_url
        self.system_id = system_id
        self.component_id = component_id
        self.name = name
        self.physics_hz = physics_hz
        # The parameters, held for the run (a reboot keeps them): ArduCopter's defaults,
        # then the config's `sim.params` (SITL's defaults file), then `params`, then the
        # keyword shortcuts below (each is a parameter in other units).
        overrides: dict[str, float] = {**cfg.params, **(params or {})}
        shortcuts = {
            "GUID_TIMEOUT": guid_timeout_s,
            "RTL_ALT": None if rtl_alt_m is None else rtl_alt_m * 100.0,
            "RTL_SPEED": None if rtl_speed_mps is None else rtl_speed_mps * 100.0,
            "LAND_SPEED": None if land_speed_mps is None else land_speed_mps * 100.0,
            "LAND_SPEED_HIGH": None if land_speed_high_mps is None else land_speed_high_mps * 100.0,
        }
        overrides.update({k: v for k, v in shortcuts.items() if v is not None})
        overrides.setdefault("MAV_SYSID", float(system_id))
        self.params = ParamStore(overrides)
        # DISARM_DELAY is whole seconds (AP_Int8); tests may ask for a shorter delay.
        self._auto_disarm_override_s = auto_disarm_s
        self.reboot_s = reboot_s
        self._dt_s = 1.0 / physics_hz
        rates = DEFAULT_RATES_HZ if telemetry_rates_hz is None else telemetry_rates_hz
        self._default_rates_hz = dict(rates)
        self._track_period_s = 1.0 / track_hz if track_hz > 0 else math.inf

        self._dyn = QuadDynamics(
            velocity_lag_s=cfg.velocity_lag_s,
            max_accel_mps2=cfg.max_accel_mps2,
            takeoff_speed_mps=cfg.takeoff_speed_mps,
            max_horizontal_mps=max_horizontal_mps,
            max_climb_mps=max_climb_mps,
            max_descent_mps=max_descent_mps,
            spool_up_s=spool_up_s,
        )
        self._home_lat_e7 = round(cfg.home_lat_deg * 1e7)
        self._home_lon_e7 = round(cfg.home_lon_deg * 1e7)
        self._lon_scale = max(math.cos(math.radians(cfg.home_lat_deg)), 1e-6)

        # --- public records (bounded) and counters
        self.ready = asyncio.Event()
        self.setpoints: deque[SetpointRecord] = deque(maxlen=record_maxlen)
        self.commands: deque[CommandRecord] = deque(maxlen=record_maxlen)
        self.gimbal: deque[GimbalRecord] = deque(maxlen=record_maxlen)
        self.statustexts: deque[StatusTextRecord] = deque(maxlen=record_maxlen)
        self.track: deque[TruthSample] = deque(maxlen=record_maxlen)
        self.received: Counter[str] = Counter()  # every decoded message, by type
        self.rejected: Counter[str] = Counter()  # decoded but unusable, by reason
        self.takeoff_aborted_by_setpoint = 0
        self.takeoff_interrupted_in_air = 0
        self.setpoint_timeouts = 0
        self.auto_disarms = 0
        self.reboots = 0
        self.encode_errors = 0
        self.overruns = 0  # physics ticks so late the clock was re-anchored
        self.max_altitude_m = 0.0

        # --- autopilot state (reset by _boot)
        self._ep: MavlinkEndpoint | None = None
        self._now_s = 0.0
        self._boot_s = 0.0
        self.mode = CopterMode.STABILIZE
        self._armed_at_s: float | None = None
        self._landed_since_s: float | None = None
        self._ekf_announced = False
        self._last_setpoint_s = -math.inf
        self._setpoint_timed_out = True
        self._rtl_phase: str | None = None
        self._rtl_alt_m = self.rtl_alt_m
        self._interval_s: dict[int, float] = {}
        self._next_due_s: dict[int, float] = {}
        self._next_track_s = 0.0
        self._paused_until_s = -math.inf
        self._reboot_until_s: float | None = None
        self._armed_time_s = 0.0  # battery model
        self._pending: list[int] = []  # message ids to send after the current ACK
        self._reboot_requested = False
        self._param_protocol: ParamProtocol | None = None
        self._builders: dict[int, Callable[[float], MAVLinkMessage | None]] = {
            mavlink2.MAVLINK_MSG_ID_HEARTBEAT: self._heartbeat,
            mavlink2.MAVLINK_MSG_ID_SYS_STATUS: self._sys_status,
            mavlink2.MAVLINK_MSG_ID_GPS_RAW_INT: self._gps_raw_int,
            mavlink2.MAVLINK_MSG_ID_ATTITUDE: self._attitude,
            mavlink2.MAVLINK_MSG_ID_LOCAL_POSITION_NED: self._local_position_ned,
            mavlink2.MAVLINK_MSG_ID_GLOBAL_POSITION_INT: self._global_position_int,
            mavlink2.MAVLINK_MSG_ID_VFR_HUD: self._vfr_hud,
            mavlink2.MAVLINK_MSG_ID_EKF_STATUS_REPORT: self._ekf_status_report,
            mavlink2.MAVLINK_MSG_ID_EXTENDED_SYS_STATE: self._extended_sys_state,
            mavlink2.MAVLINK_MSG_ID_HOME_POSITION: self._home_position,
            mavlink2.MAVLINK_MSG_ID_AUTOPILOT_VERSION: self._autopilot_version,
        }
        self._handlers: dict[str, Callable[[Any, float], None]] = {
            "COMMAND_LONG": self._on_command_long,
            "COMMAND_INT": self._on_command_int,
            "SET_MODE": self._on_set_mode,
            "SET_POSITION_TARGET_LOCAL_NED": self._on_set_position_target_local_ned,
            "TIMESYNC": self._on_timesync,
            "REQUEST_DATA_STREAM": self._on_request_data_stream,
            "GIMBAL_MANAGER_SET_PITCHYAW": self._on_gimbal_manager_set_pitchyaw,
            "MOUNT_CONTROL": self._on_mount_control,
            "PARAM_REQUEST_LIST": self._on_param_request_list,
            "PARAM_REQUEST_READ": self._on_param_request_read,
            "PARAM_SET": self._on_param_set,
            "MISSION_REQUEST_LIST": self._on_mission_request_list,
        }
        self._commands: dict[int, Callable[[tuple[float, ...], float], int]] = {
            mavlink2.MAV_CMD_COMPONENT_ARM_DISARM: self._cmd_arm_disarm,
            mavlink2.MAV_CMD_NAV_TAKEOFF: self._cmd_takeoff,
            mavlink2.MAV_CMD_NAV_LAND: lambda p, t: self._mode_result(CopterMode.LAND, t),
            mavlink2.MAV_CMD_NAV_RETURN_TO_LAUNCH: lambda p, t: self._mode_result(
                CopterMode.RTL, t
            ),
            mavlink2.MAV_CMD_DO_SET_MODE: self._cmd_do_set_mode,
            mavlink2.MAV_CMD_SET_MESSAGE_INTERVAL: self._cmd_set_message_interval,
            mavlink2.MAV_CMD_REQUEST_MESSAGE: self._cmd_request_message,
            mavlink2.MAV_CMD_REQUEST_AUTOPILOT_CAPABILITIES: lambda p, t: self._queue(
                mavlink2.MAVLINK_MSG_ID_AUTOPILOT_VERSION
            ),
            mavlink2.MAV_CMD_GET_HOME_POSITION: lambda p, t: self._queue(
                mavlink2.MAVLINK_MSG_ID_HOME_POSITION
            ),
            mavlink2.MAV_CMD_CONDITION_YAW: self._cmd_condition_yaw,
            mavlink2.MAV_CMD_DO_MOUNT_CONTROL: self._cmd_do_mount_control,
            mavlink2.MAV_CMD_DO_GIMBAL_MANAGER_PITCHYAW: self._cmd_gimbal_manager_pitchyaw,
            mavlink2.MAV_CMD_PREFLIGHT_REBOOT_SHUTDOWN: self._cmd_reboot,
        }
        self._boot(0.0)

    # ============================================================ parameters
    # Read live, as ArduPilot reads most parameters every loop: a PARAM_SET acts at once.
    @property
    def guid_timeout_s(self) -> float:
        return self.params["GUID_TIMEOUT"]

    @property
    def auto_disarm_s(self) -> float:
        if self._auto_disarm_override_s is not None:
            return self._auto_disarm_override_s
        return self.params["DISARM_DELAY"]

    @property
    def rtl_alt_m(self) -> float:
        return self.params["RTL_ALT"] / 100.0

    @property
    def rtl_speed_mps(self) -> float:
        speed = self.params["RTL_SPEED"]
        return (speed if speed > 0 else self.params["WPNAV_SPEED"]) / 100.0

    @property
    def land_speed_mps(self) -> float:
        return self.params["LAND_SPEED"] / 100.0

    @property
    def land_speed_high_mps(self) -> float:
        speed = self.params["LAND_SPEED_HIGH"]
        return (speed if speed > 0 else self.params["WPNAV_SPEED_DN"]) / 100.0

    # ================================================================ public
    @property
    def local_port(self) -> int:
        """The bound port (after `ready`), useful with port 0."""
        return self._ep.local_port if self._ep is not None else 0

    async def started(self) -> int:
        """Wait until the endpoint is bound; return `local_port`."""
        await self.ready.wait()
        return self.local_port

    @property
    def link_stats(self) -> LinkStats:
        """The endpoint's counters (bad_packets: undecodable bytes)."""
        return self._ep.stats if self._ep is not None else LinkStats()

    @property
    def malformed(self) -> int:
        """Hostile input seen: undecodable packets plus decoded messages that broke a rule."""
        return self.link_stats.bad_packets + self.rejected["handler_error"]

    @property
    def armed(self) -> bool:
        return self._dyn.armed

    @property
    def custom_mode(self) -> int:
        return int(self.mode)

    @property
    def landed(self) -> bool:
        return self._dyn.landed

    @property
    def taking_off(self) -> bool:
        return self._dyn.taking_off

    @property
    def rebooting(self) -> bool:
        return self._reboot_until_s is not None

    @property
    def state(self) -> QuadState:
        """The live physical state (mutable: read, do not write)."""
        return self._dyn.state

    def ekf_ready(self, now_s: float | None = None) -> bool:
        t = self._now_s if now_s is None else now_s
        return not self.rebooting and t - self._boot_s >= self.cfg.ekf_ready_s

    def truth(self) -> TruthSample:
        """A snapshot of where the vehicle really is, now."""
        return self._sample(self._now_s)

    def setpoints_obeyed(self) -> list[SetpointRecord]:
        return [r for r in self.setpoints if r.obeyed]

    # -------------------------------------------------------- fault hooks
    def set_mode_by_pilot(self, custom_mode: int) -> bool:
        """The safety pilot flips the RC mode switch. Returns whether the mode changed."""
        return self._set_mode(custom_mode, self._clock(), reason="RC")

    def pause_telemetry(self, duration_s: float) -> None:
        """Send nothing at all for `duration_s` (downlink blackout); keep obeying."""
        self._paused_until_s = self._clock() + max(0.0, duration_s)

    def reboot(self, down_s: float | None = None) -> None:
        """Power-cycle: silent for `down_s` (default `reboot_s`), then boots disarmed on the
        ground, STABILIZE, estimator not ready, default telemetry rates."""
        now = self._clock()
        self._reboot_until_s = now + (self.reboot_s if down_s is None else max(0.0, down_s))
        s = self._dyn.state
        self._dyn.reset(north_m=s.north_m, east_m=s.east_m, yaw_rad=s.yaw_rad)
        self.reboots += 1

    # ------------------------------------------------------------- running
    async def run(self) -> None:
        """Open the endpoint, fly and stream until cancelled."""
        endpoint = MavlinkEndpoint(
            self.link_url,
            source_system=self.system_id,
            source_component=self.component_id,
            on_message=self._on_message,
            name=self.name,
        )
        self._ep = endpoint
        self._param_protocol = ParamProtocol(self.params, endpoint.mav, self._send)
        try:
            await endpoint.open()
            start_s = time.monotonic()
            self._boot(start_s)
            self.ready.set()
            async with asyncio.TaskGroup() as tasks:
                tasks.create_task(endpoint.run(), name=f"{self.name}-link")
                tasks.create_task(self._physics(start_s), name=f"{self.name}-physics")
        finally:
            self.ready.clear()
            await endpoint.close()

    async def _physics(self, start_s: float) -> None:
        """Step the physics on absolute deadlines: tick n is due at start + n * dt."""
        dt = self._dt_s
        n = 0
        while True:
            n += 1
            deadline = start_s + n * dt
            delay = deadline - time.monotonic()
            await asyncio.sleep(delay if delay > 0 else 0)
            now = time.monotonic()
            if now - deadline > 0.5:  # stalled (suspended, debugger): do not replay it
                n = int((now - start_s) / dt)
                self.overruns += 1
            try:
                self._tick(now)
            except Exception:  # a bug here must not take the link down with it
                self.rejected["tick_error"] += 1
                if self.rejected["tick_error"] == 1:
                    log.exception("sim vehicle tick failed", vehicle=self.name)

    def _clock(self) -> float:
        return time.monotonic() if self._ep is not None else self._now_s

    # ============================================================== the tick
    def _tick(self, now_s: float) -> None:
        self._now_s = now_s
        if self._reboot_until_s is not None:
            if now_s < self._reboot_until_s:
                return
            self._reboot_until_s = None
            self._boot(now_s)
        dyn = self._dyn

        if not self._ekf_announced and self.ekf_ready(now_s):
            self._ekf_announced = True
            self._statustext(mavlink2.MAV_SEVERITY_INFO, "EKF3 IMU0 is using GPS")

        # GUID_TIMEOUT: velocity control with no fresh setpoint stops
        if (
            self.mode is CopterMode.GUIDED
            and dyn.guidance is Guidance.VELOCITY
            and not self._setpoint_timed_out
            and now_s - self._last_setpoint_s > self.guid_timeout_s
        ):
            self._setpoint_timed_out = True
            self.setpoint_timeouts += 1
            dyn.set_velocity(0.0, 0.0, 0.0, yaw_rate_rps=0.0)

        if self.mode is CopterMode.RTL:
            self._rtl_step()

        was_landed = dyn.landed
        dyn.step(self._dt_s)
        if dyn.armed:
            self._armed_time_s += self._dt_s

        # landing in LAND / RTL disarms at touchdown, as ArduCopter does
        if dyn.armed and dyn.landed and self.mode in (CopterMode.LAND, CopterMode.RTL):
            self._disarm(now_s, "Disarming motors")
        # DISARM_DELAY: armed, on the ground and not taking off
        if dyn.armed and dyn.landed and not dyn.taking_off:
            if self._landed_since_s is None or not was_landed:
                self._landed_since_s = now_s
            elif self.auto_disarm_s > 0 and now_s - self._landed_since_s >= self.auto_disarm_s:
                self.auto_disarms += 1
                self._disarm(now_s, "Disarming motors")
        else:
            self._landed_since_s = None

        alt = dyn.state.altitude_m
        if alt > self.max_altitude_m:
            self.max_altitude_m = alt
        if now_s >= self._next_track_s:
            self._next_track_s = now_s + self._track_period_s
            self.track.append(self._sample(now_s))
        self._stream(now_s)

    def _rtl_step(self) -> None:
        dyn = self._dyn
        s = dyn.state
        if self._rtl_phase == "climb" and s.altitude_m >= self._rtl_alt_m - 0.3:
            self._rtl_phase = "return"
            dyn.set_position(0.0, 0.0, -self._rtl_alt_m, speed_mps=self.rtl_speed_mps)
        elif (
            self._rtl_phase == "return"
            and math.hypot(s.north_m, s.east_m) < 1.0
            and s.groundspeed_mps < 0.5
        ):
            self._rtl_phase = "land"
            self._land()

    def _stream(self, now_s: float) -> None:
        for msg_id, interval in self._interval_s.items():
            if interval <= 0 or now_s < self._next_due_s.get(msg_id, 0.0):
                continue
            due = self._next_due_s.get(msg_id, now_s) + interval
            self._next_due_s[msg_id] = due if due > now_s else now_s + interval
            self._send_id(msg_id, now_s)

    # ================================================================ boot
    def _boot(self, now_s: float) -> None:
        self._gcs_heard = False
        self._now_s = now_s
        self._boot_s = now_s
        self.mode = CopterMode.STABILIZE
        self._armed_at_s = None
        self._landed_since_s = None
        self._ekf_announced = False
        self._last_setpoint_s = -math.inf
        self._setpoint_timed_out = True
        self._rtl_phase = None
        self._rtl_alt_m = self.rtl_alt_m
        rates = self._default_rates_hz
        self._interval_s = {k: (1.0 / v if v > 0 else 0.0) for k, v in rates.items()}
        self._next_due_s = dict.fromkeys(self._interval_s, now_s)
        self._next_track_s = now_s
        if self._ep is not None:
            self._ep.mav.seq = 0
            self._statustext(mavlink2.MAV_SEVERITY_INFO, "ArduCopter V4.5.7 (flyer sim)")
            self._statustext(mavlink2.MAV_SEVERITY_INFO, "Frame: QUAD/X")

    # ============================================================ receiving
    def _on_message(self, msg: MAVLinkMessage, t_rx_s: float) -> None:
        try:
            kind = msg.get_type()
            self.received[kind] += 1
            self._now_s = max(self._now_s, t_rx_s)
            if self._reboot_until_s is not None:
                self.rejected["rebooting"] += 1
                return
            if not self._gcs_heard:
                # The first packet from a GCS: over udpin that is when the vehicle learns
                # where to send. Answer with a heartbeat now rather than at the next
                # 1 Hz boundary, as if the GCS had connected on one.
                self._gcs_heard = True
                self._send_id(mavlink2.MAVLINK_MSG_ID_HEARTBEAT, t_rx_s)
            handler = self._handlers.get(kind)
            if handler is not None:
                handler(msg, t_rx_s)
        except Exception:  # hostile input must never break the vehicle
            self.rejected["handler_error"] += 1
            if self.rejected["handler_error"] == 1:
                log.warning("sim vehicle could not use a message", vehicle=self.name, exc_info=True)
        finally:
            self._pending.clear()

    def _for_me(self, msg: Any) -> bool:
        system = int(getattr(msg, "target_system", 0))
        component = int(getattr(msg, "target_component", 0))
        mine = system in (0, self.system_id) and component in (0, self.component_id)
        if not mine:
            self.rejected["wrong_target"] += 1
        return mine

    # ------------------------------------------------------------ commands
    def _on_command_long(self, msg: Any, t: float) -> None:
        if not self._for_me(msg):
            return
        params = (msg.param1, msg.param2, msg.param3, msg.param4, msg.param5, msg.param6,
                  msg.param7)
        self._command(int(msg.command), params, t, "COMMAND_LONG", msg)

    def _on_command_int(self, msg: Any, t: float) -> None:
        if not self._for_me(msg):
            return
        params = (msg.param1, msg.param2, msg.param3, msg.param4, float(msg.x), float(msg.y),
                  msg.z)
        self._command(int(msg.command), params, t, "COMMAND_INT", msg)

    def _command(
        self, command: int, params: tuple[float, ...], t: float, via: str, msg: Any
    ) -> None:
        handler = self._commands.get(command)
        self._pending.clear()
        result = handler(params, t) if handler is not None else mavlink2.MAV_RESULT_UNSUPPORTED
        self._ack(command, result, msg)
        self.commands.append(
            CommandRecord(t, via, command, tuple(params), result,
                          msg.get_srcSystem(), msg.get_srcComponent())
        )
        for msg_id in self._pending:  # REQUEST_MESSAGE and friends: after the ACK
            self._send_id(msg_id, t)
        self._pending.clear()
        if self._reboot_requested:
            self._reboot_requested = False
            self.reboot()

    def _ack(self, command: int, result: int, msg: Any) -> None:
        ep = self._ep
        if ep is None:
            return
        self._send(ep.mav.command_ack_encode(
            command, result, 0, 0, msg.get_srcSystem(), msg.get_srcComponent()
        ))

    def _queue(self, msg_id: int) -> int:
        self._pending.append(msg_id)
        return mavlink2.MAV_RESULT_ACCEPTED

    def _prearm_failure(self, t: float) -> str | None:
        since_boot = t - self._boot_s
        if since_boot >= self.cfg.ekf_ready_s:
            return None
        if since_boot < 0.5 * self.cfg.ekf_ready_s:
            return "EKF attitude is bad"
        return "Need Position Estimate"

    def _cmd_arm_disarm(self, p: tuple[float, ...], t: float) -> int:
        if p[0] == 1.0:
            if self.armed:
                return mavlink2.MAV_RESULT_ACCEPTED
            if p[1] != FORCE_ARM_MAGIC:
                reason = self._prearm_failure(t)
                if reason is not None:
                    self._statustext(mavlink2.MAV_SEVERITY_CRITICAL, f"PreArm: {reason}")
                    return mavlink2.MAV_RESULT_FAILED
                if self.mode not in ARMABLE_MODES:
                    self._statustext(mavlink2.MAV_SEVERITY_CRITICAL, "Arm: Mode not armable")
                    return mavlink2.MAV_RESULT_FAILED
            self._arm(t)
            return mavlink2.MAV_RESULT_ACCEPTED
        if p[0] == 0.0:
            if not self.armed:
                return mavlink2.MAV_RESULT_ACCEPTED
            if not self._dyn.landed and p[1] != FORCE_DISARM_MAGIC:
                return mavlink2.MAV_RESULT_FAILED  # ArduCopter only disarms in the air if forced
            self._disarm(t, "Disarming motors")
            return mavlink2.MAV_RESULT_ACCEPTED
        return mavlink2.MAV_RESULT_UNSUPPORTED

    def _arm(self, t: float) -> None:
        self._dyn.arm()
        self._armed_at_s = t
        self._landed_since_s = t
        self._statustext(mavlink2.MAV_SEVERITY_INFO, "Arming motors")

    def _disarm(self, t: float, text: str) -> None:
        self._dyn.disarm()
        self._armed_at_s = None
        self._landed_since_s = None
        self._rtl_phase = None
        self._statustext(mavlink2.MAV_SEVERITY_INFO, text)

    def _cmd_takeoff(self, p: tuple[float, ...], t: float) -> int:
        dyn = self._dyn
        if self.mode is not CopterMode.GUIDED or not dyn.armed or not dyn.landed:
            return mavlink2.MAV_RESULT_FAILED
        if self._armed_at_s is None or t - self._armed_at_s < self.cfg.takeoff_refuse_s:
            return mavlink2.MAV_RESULT_FAILED  # silently, as the real one does
        altitude_m = p[6]
        if not dyn.takeoff(altitude_m):
            return mavlink2.MAV_RESULT_FAILED
        self._statustext(mavlink2.MAV_SEVERITY_INFO, f"Takeoff to {altitude_m:.1f} m")
        return mavlink2.MAV_RESULT_ACCEPTED

    def _cmd_do_set_mode(self, p: tuple[float, ...], t: float) -> int:
        if not _finite(p[0], p[1]):
            return mavlink2.MAV_RESULT_DENIED
        if int(p[0]) & mavlink2.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED == 0:
            return mavlink2.MAV_RESULT_DENIED  # ArduPilot only takes custom modes
        return self._mode_result(int(p[1]), t)

    def _mode_result(self, mode: int, t: float) -> int:
        ok = self._set_mode(mode, t, reason="GCS")
        return mavlink2.MAV_RESULT_ACCEPTED if ok else mavlink2.MAV_RESULT_FAILED

    def _on_set_mode(self, msg: Any, t: float) -> None:
        if int(msg.target_system) not in (0, self.system_id):
            self.rejected["wrong_target"] += 1
            return
        if int(msg.base_mode) & mavlink2.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED:
            result = self._mode_result(int(msg.custom_mode), t)
        else:
            result = mavlink2.MAV_RESULT_DENIED
        # ArduPilot acks the SET_MODE message with its message id as the "command"
        self._ack(mavlink2.MAVLINK_MSG_ID_SET_MODE, result, msg)
        params = (float(msg.base_mode), float(msg.custom_mode), 0.0, 0.0, 0.0, 0.0, 0.0)
        self.commands.append(CommandRecord(t, "SET_MODE", mavlink2.MAVLINK_MSG_ID_SET_MODE,
                                           params, result, msg.get_srcSystem(),
                                           msg.get_srcComponent()))

    def _set_mode(self, mode: int, t: float, *, reason: str) -> bool:
        try:
            new = CopterMode(mode)
        except ValueError:
            return False
        if new is self.mode:
            return True
        dyn = self._dyn
        if dyn.armed and new in _NAV_MODES and not self.ekf_ready(t):
            self._statustext(mavlink2.MAV_SEVERITY_WARNING,
                             f"Mode change to {new.name} failed: requires position")
            return False
        if dyn.armed and new is CopterMode.AUTO:  # no mission in this vehicle
            self._statustext(mavlink2.MAV_SEVERITY_WARNING,
                             "Mode change to AUTO failed: init failed")
            return False
        self.mode = new
        self._rtl_phase = None
        if new is CopterMode.LAND:
            self._land()
        elif new is CopterMode.RTL:
            self._start_rtl()
        else:
            dyn.hold()  # GUIDED starts by holding position; the others hover, sticks centred
        self._setpoint_timed_out = True
        self._statustext(mavlink2.MAV_SEVERITY_INFO, f"Mode {new.name} ({reason})")
        return True

    def _land(self) -> None:
        self._dyn.land(high_speed_mps=self.land_speed_high_mps, low_speed_mps=self.land_speed_mps)

    def _start_rtl(self) -> None:
        s = self._dyn.state
        if self._dyn.landed:
            self._rtl_phase = "land"
            self._land()
            return
        self._rtl_alt_m = max(self.rtl_alt_m, s.altitude_m)
        self._rtl_phase = "climb"
        self._dyn.set_position(s.north_m, s.east_m, -self._rtl_alt_m)

    def _cmd_set_message_interval(self, p: tuple[float, ...], t: float) -> int:
        if not _finite(p[0], p[1]):
            return mavlink2.MAV_RESULT_DENIED
        msg_id, interval_us = int(p[0]), int(p[1])
        if msg_id not in self._builders:
            self._statustext(mavlink2.MAV_SEVERITY_INFO, f"No ap_message for mavlink id ({msg_id})")
            return mavlink2.MAV_RESULT_DENIED
        if interval_us == 0:  # back to the default rate
            rate = self._default_rates_hz.get(msg_id, 0.0)
            interval_s = 1.0 / rate if rate > 0 else 0.0
        elif interval_us == -1:
            interval_s = 0.0
        elif interval_us < -1:
            return mavlink2.MAV_RESULT_DENIED
        else:
            interval_s = min(max(interval_us, 1000), 60_000_000) * 1e-6
        self._set_interval(msg_id, interval_s, t)
        return mavlink2.MAV_RESULT_ACCEPTED

    def _set_interval(self, msg_id: int, interval_s: float, t: float) -> None:
        self._interval_s[msg_id] = interval_s
        self._next_due_s[msg_id] = t

    def _cmd_request_message(self, p: tuple[float, ...], t: float) -> int:
        if not _finite(p[0]) or int(p[0]) not in self._builders:
            return mavlink2.MAV_RESULT_FAILED
        return self._queue(int(p[0]))

    def _on_request_data_stream(self, msg: Any, t: float) -> None:
        if not self._for_me(msg):
            return
        if msg.start_stop not in (0, 1):
            return
        rate_hz = float(msg.req_message_rate) if msg.start_stop == 1 else 0.0  # 0: stop
        stream = int(msg.req_stream_id)
        if stream == mavlink2.MAV_DATA_STREAM_ALL:
            ids = [i for group in DATA_STREAM_GROUPS.values() for i in group]
        else:
            ids = list(DATA_STREAM_GROUPS.get(stream, ()))
        for msg_id in ids:
            self._set_interval(msg_id, 1.0 / rate_hz if rate_hz > 0 else 0.0, t)

    def _cmd_condition_yaw(self, p: tuple[float, ...], t: float) -> int:
        dyn = self._dyn
        if self.mode is not CopterMode.GUIDED or dyn.landed or not _finite(p[0], p[2], p[3]):
            return mavlink2.MAV_RESULT_FAILED
        angle = math.radians(p[0])
        if p[3] != 0.0:  # relative, param3 = direction (-1 ccw, 1 cw)
            angle = dyn.state.yaw_rad + (-angle if p[2] < 0 else angle)
        s = dyn.state
        dyn.set_position(s.north_m, s.east_m, s.down_m, yaw_rad=angle)
        return mavlink2.MAV_RESULT_ACCEPTED

    def _cmd_reboot(self, p: tuple[float, ...], t: float) -> int:
        if p[0] != 1.0:
            return mavlink2.MAV_RESULT_UNSUPPORTED
        if self.armed:
            return mavlink2.MAV_RESULT_FAILED
        self._reboot_requested = True  # after the ACK has gone out
        return mavlink2.MAV_RESULT_ACCEPTED

    # ------------------------------------------------------------- gimbal
    def _cmd_do_mount_control(self, p: tuple[float, ...], t: float) -> int:
        mode = _clamp_int(p[6], -1, 255)
        self.gimbal.append(GimbalRecord(
            t, "DO_MOUNT_CONTROL", math.radians(p[0]), math.radians(p[1]), math.radians(p[2]),
            math.nan, math.nan, 0, mode,
        ))
        return mavlink2.MAV_RESULT_ACCEPTED

    def _cmd_gimbal_manager_pitchyaw(self, p: tuple[float, ...], t: float) -> int:
        self.gimbal.append(GimbalRecord(
            t, "DO_GIMBAL_MANAGER_PITCHYAW", math.radians(p[0]), math.nan, math.radians(p[1]),
            math.radians(p[2]), math.radians(p[3]), _clamp_int(p[4], 0, 2**32 - 1), -1,
        ))
        return mavlink2.MAV_RESULT_ACCEPTED

    def _on_gimbal_manager_set_pitchyaw(self, msg: Any, t: float) -> None:
        if not self._for_me(msg):
            return
        self.gimbal.append(GimbalRecord(
            t, "GIMBAL_MANAGER_SET_PITCHYAW", float(msg.pitch), math.nan, float(msg.yaw),
            float(msg.pitch_rate), float(msg.yaw_rate), int(msg.flags), -1,
        ))

    def _on_mount_control(self, msg: Any, t: float) -> None:
        if not self._for_me(msg):
            return
        self.gimbal.append(GimbalRecord(
            t, "MOUNT_CONTROL", math.radians(msg.input_a / 100.0),
            math.radians(msg.input_b / 100.0), math.radians(msg.input_c / 100.0),
            math.nan, math.nan, 0, -1,
        ))

    # ------------------------------------------------------------ setpoints
    def _on_set_position_target_local_ned(self, msg: Any, t: float) -> None:
        frame, mask = int(msg.coordinate_frame), int(msg.type_mask)
        outcome = self._apply_setpoint(msg, frame, mask, t)
        self.setpoints.append(SetpointRecord(
            t, frame, mask, float(msg.vx), float(msg.vy), float(msg.vz), float(msg.yaw_rate),
            float(msg.x), float(msg.y), float(msg.z), float(msg.yaw), int(self.mode),
            outcome in ("ok", "on_ground", "takeoff_aborted", "takeoff_interrupted"), outcome,
            self._dyn.state.altitude_m,
        ))

    def _apply_setpoint(self, msg: Any, frame: int, mask: int, t: float) -> str:
        if not self._for_me(msg):
            return "wrong_target"
        if self.mode is not CopterMode.GUIDED:
            return "not_guided"  # ArduPilot ignores setpoints outside GUIDED
        dyn = self._dyn
        spooling, climbing = dyn.spooling_up, dyn.taking_off and not dyn.landed
        if frame not in ACCEPTED_FRAMES:
            return self._guided_stop("bad_frame", spooling)
        yaw_rate = None if mask & _YAW_RATE_IGNORE else float(msg.yaw_rate)
        yaw = None if mask & _YAW_IGNORE else float(msg.yaw)
        if (yaw_rate is not None and not math.isfinite(yaw_rate)) or (
            yaw is not None and not math.isfinite(yaw)
        ):
            return self._guided_stop("non_finite", spooling)
        s = dyn.state
        if yaw is not None and frame == mavlink2.MAV_FRAME_BODY_OFFSET_NED:
            yaw += s.yaw_rad
        cos_yaw, sin_yaw = math.cos(s.yaw_rad), math.sin(s.yaw_rad)
        body = frame in _BODY_FRAMES

        if not mask & _VEL_IGNORE and mask & _POS_IGNORE:
            vx, vy, vz = float(msg.vx), float(msg.vy), float(msg.vz)
            if not _finite(vx, vy, vz):
                return self._guided_stop("non_finite", spooling)
            if body:  # yaw only: vz stays earth frame, down positive
                vx, vy = vx * cos_yaw - vy * sin_yaw, vx * sin_yaw + vy * cos_yaw
            aborted = dyn.set_velocity(vx, vy, vz, yaw_rate_rps=yaw_rate, yaw_rad=yaw)
            self._last_setpoint_s = t
            self._setpoint_timed_out = False
        elif not mask & _POS_IGNORE:
            x, y, z = float(msg.x), float(msg.y), float(msg.z)
            if not _finite(x, y, z):
                return self._guided_stop("non_finite", spooling)
            if body:
                x, y = x * cos_yaw - y * sin_yaw, x * sin_yaw + y * cos_yaw
            if frame in _RELATIVE_POSITION_FRAMES:
                x, y, z = x + s.north_m, y + s.east_m, z + s.down_m
            aborted = dyn.set_position(x, y, z, yaw_rad=yaw)
        else:
            return self._guided_stop("bad_type_mask", spooling)
        if aborted:
            self.takeoff_aborted_by_setpoint += 1
            return "takeoff_aborted"
        if climbing:
            self.takeoff_interrupted_in_air += 1
            return "takeoff_interrupted"
        return "on_ground" if dyn.landed else "ok"

    def _guided_stop(self, outcome: str, spooling: bool) -> str:
        """ArduCopter's answer to a setpoint it cannot use: stop (guided init)."""
        self._dyn.hold()
        if spooling:
            self.takeoff_aborted_by_setpoint += 1
        return outcome

    # ---------------------------------------------------------------- misc
    def _on_timesync(self, msg: Any, t: float) -> None:
        if int(msg.tc1) != 0 or self._ep is None:
            return  # an answer to someone's request, not a request
        tc1_ns = max(1, int((t - self._boot_s) * 1e9))
        self._send(self._ep.mav.timesync_encode(tc1_ns, int(msg.ts1)))

    def _on_param_request_list(self, msg: Any, t: float) -> None:
        if self._for_me(msg) and self._param_protocol is not None:
            self._param_protocol.request_list()

    def _on_param_request_read(self, msg: Any, t: float) -> None:
        if self._for_me(msg) and self._param_protocol is not None:
            self._param_protocol.request_read(msg.param_id, int(msg.param_index))

    def _on_param_set(self, msg: Any, t: float) -> None:
        if self._for_me(msg) and self._param_protocol is not None:
            before = self._param_protocol.unknown_sets + self._param_protocol.bad_values
            self._param_protocol.set(msg.param_id, float(msg.param_value))
            if self._param_protocol.unknown_sets + self._param_protocol.bad_values > before:
                self.rejected["param"] += 1

    def _on_mission_request_list(self, msg: Any, t: float) -> None:
        if self._for_me(msg) and self._ep is not None:
            self._send(self._ep.mav.mission_count_encode(
                msg.get_srcSystem(), msg.get_srcComponent(), 0, int(msg.mission_type)
            ))

    # ============================================================== sending
    def _send_id(self, msg_id: int, now_s: float) -> None:
        builder = self._builders.get(msg_id)
        if builder is None:
            return
        msg = builder(now_s)
        if msg is not None:
            self._send(msg)

    def _send(self, msg: MAVLinkMessage) -> bool:
        ep = self._ep
        if ep is None or self._reboot_until_s is not None or self._now_s < self._paused_until_s:
            return False
        seq = ep.mav.seq
        try:
            sent = ep.send(msg)
        except Exception:  # a value out of range for its field: count, never raise
            self.encode_errors += 1
            if self.encode_errors == 1:
                log.warning("sim vehicle could not encode", type=msg.get_type(), exc_info=True)
            return False
        if sent and ep.mav.seq == seq:
            # MavlinkEndpoint.send packs without advancing the sequence number (the codec's
            # own send() does that); advance it so receivers can count losses.
            ep.mav.seq = (seq + 1) % 256
        return sent

    def _statustext(self, severity: int, text: str) -> None:
        self.statustexts.append(StatusTextRecord(self._now_s, severity, text))
        if self._ep is not None:
            self._send(self._ep.mav.statustext_encode(severity, text.encode()[:50]))

    # --------------------------------------------------------- telemetry
    def _boot_ms(self, now_s: float) -> int:
        return int((now_s - self._boot_s) * 1000.0) & 0xFFFFFFFF

    def _lat_lon_e7(self) -> tuple[int, int]:
        s = self._dyn.state
        lat = self._home_lat_e7 + s.north_m / _LATLON_TO_M
        lon = self._home_lon_e7 + s.east_m / (_LATLON_TO_M * self._lon_scale)
        return _clamp_int(lat, -900_000_000, 900_000_000), _clamp_int(
            lon, -1_800_000_000, 1_800_000_000
        )

    def _heartbeat(self, now_s: float) -> MAVLinkMessage | None:
        assert self._ep is not None
        base = (
            mavlink2.MAV_MODE_FLAG_STABILIZE_ENABLED
            | mavlink2.MAV_MODE_FLAG_MANUAL_INPUT_ENABLED
            | mavlink2.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED
        )
        if self.mode in _NAV_MODES:
            base |= mavlink2.MAV_MODE_FLAG_GUIDED_ENABLED
        if self.armed:
            base |= mavlink2.MAV_MODE_FLAG_SAFETY_ARMED
        status = mavlink2.MAV_STATE_ACTIVE if self.armed else mavlink2.MAV_STATE_STANDBY
        return self._ep.mav.heartbeat_encode(
            mavlink2.MAV_TYPE_QUADROTOR, mavlink2.MAV_AUTOPILOT_ARDUPILOTMEGA, base,
            int(self.mode), status, 3,
        )

    def _sys_status(self, now_s: float) -> MAVLinkMessage | None:
        assert self._ep is not None
        healthy = _SENSORS
        if not self.ekf_ready(now_s):
            healthy &= ~(mavlink2.MAV_SYS_STATUS_PREARM_CHECK | mavlink2.MAV_SYS_STATUS_AHRS)
        enabled = _SENSORS
        if not self.armed:
            enabled &= ~mavlink2.MAV_SYS_STATUS_SENSOR_MOTOR_OUTPUTS
        remaining = max(0.0, 100.0 - self._armed_time_s / 36.0)  # about an hour of flight
        flying = self.armed and not self._dyn.landed
        current_ca = 1500 if flying else 200 if self.armed else 50
        voltage_mv = int(12600 - 2100 * (1.0 - remaining / 100.0))
        return self._ep.mav.sys_status_encode(
            _SENSORS, enabled, healthy, 200, voltage_mv, current_ca, int(remaining),
            0, 0, 0, 0, 0, 0,
        )

    def _gps_raw_int(self, now_s: float) -> MAVLinkMessage | None:
        assert self._ep is not None
        s = self._dyn.state
        lat, lon = self._lat_lon_e7()
        fixed = now_s - self._boot_s >= 0.5 * self.cfg.ekf_ready_s
        return self._ep.mav.gps_raw_int_encode(
            int((now_s - self._boot_s) * 1e6), 3 if fixed else 1, lat, lon,
            _clamp_int((self.cfg.home_alt_m + s.altitude_m) * 1000.0, -2**31, 2**31 - 1),
            121, 200, _clamp_int(s.groundspeed_mps * 100.0, 0, 65534),
            _cdeg_360(math.atan2(s.ve_mps, s.vn_mps)), 12 if fixed else 4,
        )

    def _attitude(self, now_s: float) -> MAVLinkMessage | None:
        assert self._ep is not None
        s = self._dyn.state
        return self._ep.mav.attitude_encode(
            self._boot_ms(now_s), s.roll_rad, s.pitch_rad, s.yaw_rad,
            s.roll_rate_rps, s.pitch_rate_rps, s.yaw_rate_rps,
        )

    def _local_position_ned(self, now_s: float) -> MAVLinkMessage | None:
        if not self.ekf_ready(now_s):
            return None  # no EKF origin yet: ArduPilot does not send it
        assert self._ep is not None
        s = self._dyn.state
        return self._ep.mav.local_position_ned_encode(
            self._boot_ms(now_s), s.north_m, s.east_m, s.down_m, s.vn_mps, s.ve_mps, s.vd_mps
        )

    def _global_position_int(self, now_s: float) -> MAVLinkMessage | None:
        assert self._ep is not None
        s = self._dyn.state
        lat, lon = self._lat_lon_e7()
        return self._ep.mav.global_position_int_encode(
            self._boot_ms(now_s), lat, lon,
            _clamp_int((self.cfg.home_alt_m + s.altitude_m) * 1000.0, -2**31, 2**31 - 1),
            _clamp_int(s.altitude_m * 1000.0, -2**31, 2**31 - 1),
            _i16(s.vn_mps * 100.0), _i16(s.ve_mps * 100.0), _i16(s.vd_mps * 100.0),
            _cdeg_360(s.yaw_rad),
        )

    def _vfr_hud(self, now_s: float) -> MAVLinkMessage | None:
        assert self._ep is not None
        s = self._dyn.state
        flying = self.armed and not s.landed
        throttle = _clamp_int(38.0 - 3.0 * s.ad_mps2, 0, 100) if flying else 0
        speed = s.groundspeed_mps
        return self._ep.mav.vfr_hud_encode(
            speed, speed, _cdeg_360(s.yaw_rad) // 100, throttle,
            self.cfg.home_alt_m + s.altitude_m, -s.vd_mps,
        )

    def _ekf_status_report(self, now_s: float) -> MAVLinkMessage | None:
        assert self._ep is not None
        since_boot = now_s - self._boot_s
        if self.ekf_ready(now_s):
            flags, variance = EKF_HEALTHY_FLAGS, 0.02
        elif since_boot >= 0.5 * self.cfg.ekf_ready_s:
            flags, variance = mavlink2.EKF_ATTITUDE | mavlink2.EKF_CONST_POS_MODE, 0.8
        else:
            flags, variance = mavlink2.EKF_UNINITIALIZED, 1.0
        return self._ep.mav.ekf_status_report_encode(
            flags, variance, variance, variance, variance, 0.0, 0.0
        )

    def _extended_sys_state(self, now_s: float) -> MAVLinkMessage | None:
        assert self._ep is not None
        dyn = self._dyn
        if dyn.landed:
            landed = mavlink2.MAV_LANDED_STATE_ON_GROUND
        elif dyn.taking_off:
            landed = mavlink2.MAV_LANDED_STATE_TAKEOFF
        elif dyn.landing:
            landed = mavlink2.MAV_LANDED_STATE_LANDING
        else:
            landed = mavlink2.MAV_LANDED_STATE_IN_AIR
        return self._ep.mav.extended_sys_state_encode(mavlink2.MAV_VTOL_STATE_UNDEFINED, landed)

    def _home_position(self, now_s: float) -> MAVLinkMessage | None:
        assert self._ep is not None
        return self._ep.mav.home_position_encode(
            self._home_lat_e7, self._home_lon_e7, round(self.cfg.home_alt_m * 1000.0),
            0.0, 0.0, 0.0, [1.0, 0.0, 0.0, 0.0], 0.0, 0.0, 0.0,
            int((now_s - self._boot_s) * 1e6),
        )

    def _autopilot_version(self, now_s: float) -> MAVLinkMessage | None:
        assert self._ep is not None
        capabilities = (
            mavlink2.MAV_PROTOCOL_CAPABILITY_MAVLINK2
            | mavlink2.MAV_PROTOCOL_CAPABILITY_SET_POSITION_TARGET_LOCAL_NED
            | mavlink2.MAV_PROTOCOL_CAPABILITY_COMMAND_INT
            | mavlink2.MAV_PROTOCOL_CAPABILITY_PARAM_FLOAT
        )
        version = (4 << 24) | (5 << 16) | (7 << 8) | mavlink2.FIRMWARE_VERSION_TYPE_OFFICIAL
        return self._ep.mav.autopilot_version_encode(
            capabilities, version, 0, 0, 0, [0] * 8, [0] * 8, [0] * 8, 0, 0, 0
        )

    def _sample(self, now_s: float) -> TruthSample:
        s = self._dyn.state
        return TruthSample(
            now_s, s.north_m, s.east_m, s.down_m, s.altitude_m, s.vn_mps, s.ve_mps, s.vd_mps,
            s.roll_rad, s.pitch_rad, s.yaw_rad, s.yaw_rate_rps, self.armed, s.landed,
            int(self.mode), s.distance_m,
        )


async def serve_sim_vehicle(
    cfg: SimConfig, url: LinkUrl, *, stop: asyncio.Event, **options: Any
) -> None:
    """Run a SimVehicle on `url` until `stop` is set; log one line once it listens.

    `options` are SimVehicle's keyword arguments. Raises LinkError if the link cannot open.
    """
    vehicle = SimVehicle(cfg, url, **options)
    try:
        async with asyncio.TaskGroup() as tasks:
            runner = tasks.create_task(vehicle.run(), name="sim-vehicle")
            port = await vehicle.started()
            log.info(
                "sim vehicle listening", link=str(url), port=port,
                system_id=vehicle.system_id, component_id=vehicle.component_id,
            )
            await stop.wait()
            runner.cancel()  # a child cancelled on purpose is not an error for the group
    except ExceptionGroup as group:
        if len(group.exceptions) == 1:
            raise group.exceptions[0] from None
        raise


__all__ = [
    "ACCEPTED_FRAMES",
    "ARMABLE_MODES",
    "DEFAULT_RATES_HZ",
    "EKF_HEALTHY_FLAGS",
    "CommandRecord",
    "CopterMode",
    "GimbalRecord",
    "SetpointRecord",
    "SimVehicle",
    "StatusTextRecord",
    "TruthSample",
    "serve_sim_vehicle",
]
