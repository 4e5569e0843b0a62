"""The camera gimbal: on the velocity vector, plus where the person looks (design §2).

`GimbalAim` is pure: the base angles of the newest velocity command (flight-path angle,
sideslip from the nose: `flyer.mapping.feedback.gimbal_base`) plus the head's pitch and
yaw (`gimbal_command`, clipped to the gimbal's range), then slewed at most
`max_rate_dps`. `GimbalOutput` streams it at the tick rate with the vehicle session's
codec, as one of:

- `GIMBAL_MANAGER_SET_PITCHYAW` (ArduPilot 4.3+, PX4): angles in rad, rates NaN (angle
  control), flags ROLL_LOCK | PITCH_LOCK (pitch against the horizon) |
  YAW_IN_VEHICLE_FRAME (yaw from the nose), gimbal_device_id 0 (the primary gimbal);
- `MOUNT_CONTROL` (`protocol: mount_control`, older firmware): input_a pitch, input_c
  yaw, centidegrees; the mount is first put in MAVLink-targeting mode with
  `MAV_CMD_DO_MOUNT_CONTROL` (param7 = MAV_MOUNT_MODE_MAVLINK_TARGETING).
"""

from __future__ import annotations

import math
from typing import Any

import structlog
from pymavlink.dialects.v20 import ardupilotmega as mav

from flyer.config import Config, GimbalConfig
from flyer.mapping.feedback import gimbal_base, gimbal_base_yaw, gimbal_command
from flyer.mapping.hands import clamp_dt_s
from flyer.messages import GimbalCommand, HeadPose, VelocityCommand
from flyer.vehicle.session import RESULT_NAMES, VehicleSession

log = structlog.get_logger("flyer.devices")

PITCHYAW_FLAGS = (
    mav.GIMBAL_MANAGER_FLAGS_ROLL_LOCK
    | mav.GIMBAL_MANAGER_FLAGS_PITCH_LOCK
    | mav.GIMBAL_MANAGER_FLAGS_YAW_IN_VEHICLE_FRAME
)


def _step(current: float, target: float, max_step: float) -> float:
    return current + max(-max_step, min(max_step, target - current))


class GimbalAim:
    """Where the camera should look, moving at most `max_rate_dps` (pure)."""

    def __init__(self, cfg: GimbalConfig) -> None:
        self._cfg = cfg
        self._max_rate_rps = math.radians(cfg.max_rate_dps)
        self._yaw_limit_rad = math.radians(cfg.yaw_limit_deg)
        self.pitch_rad = 0.0
        self.yaw_rad = 0.0
        self.base_yaw_rad = 0.0  # the velocity vector's sideslip, kept continuous

    def target(
        self, cmd: VelocityCommand | None, head: HeadPose | None, now_s: float
    ) -> GimbalCommand:
        """The unslewed aim: velocity vector plus head, clipped to the range."""
        base = (0.0, 0.0)
        if cmd is not None:
            pitch = gimbal_base(cmd.vx_mps, cmd.vy_mps, cmd.vz_up_mps)[0]
            self.base_yaw_rad = gimbal_base_yaw(
                self.base_yaw_rad, cmd.vx_mps, cmd.vy_mps, self._yaw_limit_rad
            )
            base = (pitch, self.base_yaw_rad)
        head_pitch = head.pitch_rad if head is not None else 0.0
        head_yaw = head.yaw_rad if head is not None else 0.0
        return gimbal_command(base, head_pitch, head_yaw, self._cfg, now_s)

    def update(
        self, cmd: VelocityCommand | None, head: HeadPose | None, now_s: float, dt_s: float
    ) -> GimbalCommand:
        """One tick: no command is straight ahead, no (fresh) head is head centred."""
        goal = self.target(cmd, head, now_s)
        max_step = self._max_rate_rps * clamp_dt_s(dt_s)
        self.pitch_rad = _step(self.pitch_rad, goal.pitch_rad, max_step)
        self.yaw_rad = _step(self.yaw_rad, goal.yaw_rad, max_step)
        return GimbalCommand(self.pitch_rad, self.yaw_rad, now_s)


def _cdeg(angle_rad: float) -> int:
    return round(max(-18000.0, min(18000.0, math.degrees(angle_rad) * 100.0)))


def encode_gimbal(
    codec: mav.MAVLink, cmd: GimbalCommand, protocol: str, target_system: int,
    target_component: int,
) -> mav.MAVLink_message:
    """The gimbal message of `protocol` for `cmd` (not yet packed)."""
    if protocol == "mount_control":
        return codec.mount_control_encode(
            target_system, target_component, _cdeg(cmd.pitch_rad), 0, _cdeg(cmd.yaw_rad), 0
        )
    return codec.gimbal_manager_set_pitchyaw_encode(
        target_system, target_component, PITCHYAW_FLAGS, 0, cmd.pitch_rad, cmd.yaw_rad,
        math.nan, math.nan,
    )  # fmt: skip


class GimbalOutput:
    """Streams the aim to the vehicle's gimbal, one message per control tick."""

    def __init__(self, cfg: GimbalConfig, session: VehicleSession) -> None:
        self.cfg = cfg
        self.session = session
        self.aim = GimbalAim(cfg)
        self.commands_sent = 0
        self.send_failed = 0
        self.setup_result: str | None = None
        self.last: GimbalCommand | None = None

    def tick(
        self, cmd: VelocityCommand | None, head: HeadPose | None, now_s: float, dt_s: float
    ) -> None:
        aim = self.aim.update(cmd, head, now_s, dt_s)
        s = self.session
        msg = encode_gimbal(
            s.endpoint.mav, aim, self.cfg.protocol, s.cfg.target_system, s.cfg.target_component
        )
        if s.endpoint.send(msg):
            self.commands_sent += 1
            self.last = aim
        else:
            self.send_failed += 1

    async def run(self) -> None:
        """Once the vehicle is there: take control of the gimbal (mount mode, or primary
        control of the gimbal manager); log the answer once. Streaming is `tick`'s."""
        s = self.session
        await s.first_heartbeat.wait()
        if self.cfg.protocol == "mount_control":
            command, params = mav.MAV_CMD_DO_MOUNT_CONTROL, (
                0, 0, 0, 0, 0, 0, mav.MAV_MOUNT_MODE_MAVLINK_TARGETING,
            )
        else:
            # PX4 takes set-pitchyaw only from the primary control; ArduPilot 4.5+ too.
            command, params = mav.MAV_CMD_DO_GIMBAL_MANAGER_CONFIGURE, (
                s.cfg.source_system, s.cfg.source_component, -1, -1, 0, 0, 0,
            )
        result = await s.command(command, *params)
        self.setup_result = "no answer" if result is None else RESULT_NAMES.get(result, str(result))
        log.info("gimbal", protocol=self.cfg.protocol, setup=self.setup_result)

    def stats(self) -> dict[str, Any]:
        last = self.last
        return {
            "protocol": self.cfg.protocol,
            "commands_sent": self.commands_sent,
            "send_failed": self.send_failed,
            "setup": self.setup_result,
            "last_pitch_deg": round(math.degrees(last.pitch_rad), 2) if last else None,
            "last_yaw_deg": round(math.degrees(last.yaw_rad), 2) if last else None,
        }


def make_gimbal_output(cfg: Config, session: VehicleSession) -> GimbalOutput | None:
    """The gimbal stream, when `feedback.gimbal.enabled`."""
    if not cfg.feedback.gimbal.enabled:
        return None
    return GimbalOutput(cfg.feedback.gimbal, session)
