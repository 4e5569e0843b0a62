"""Which telemetry the simulated vehicle sends, and when: ArduPilot's two mechanisms.

Pure: no I/O; `due(now_s)` takes the time from the caller.

- Stream groups (REQUEST_DATA_STREAM, the SRn_ parameters): ArduCopter's defaults are 0 Hz
  on every port (ArduCopter/GCS_Mavlink.cpp), so **nothing streams until asked** but the
  HEARTBEAT (always 1 Hz). REQUEST_DATA_STREAM sets the group's SRn_ parameter
  (GCS_MAVLINK::handle_request_data_stream: `streamRates[i].set_and_save_ifchanged(freq)`),
  so the rate holds over a reboot. The groups are ArduCopter's `STREAM_*` lists
  (ArduCopter/GCS_Mavlink.cpp), restricted to what this vehicle builds; EXTENDED_SYS_STATE
  is in none of them, so a GCS relying on the data-stream fallback never gets a landed state.
- Message intervals (MAV_CMD_SET_MESSAGE_INTERVAL, GCS_MAVLINK::set_message_interval):
  a per-message override of the group's rate; interval 0 returns the message to its group's
  rate, -1 stops it. Overrides do not survive a reboot.
"""

from __future__ import annotations

import math
from collections.abc import Mapping

from pymavlink.dialects.v20 import ardupilotmega as mavlink2

from flyer.sim.params import STREAMS, ParamStore

# ArduCopter's STREAM_* groups: the messages of each that this vehicle can build.
STREAM_MESSAGES: Mapping[str, tuple[int, ...]] = {
    "EXT_STAT": (mavlink2.MAVLINK_MSG_ID_SYS_STATUS, mavlink2.MAVLINK_MSG_ID_GPS_RAW_INT),
    "POSITION": (
        mavlink2.MAVLINK_MSG_ID_GLOBAL_POSITION_INT,
        mavlink2.MAVLINK_MSG_ID_LOCAL_POSITION_NED,
    ),
    "EXTRA1": (mavlink2.MAVLINK_MSG_ID_ATTITUDE,),
    "EXTRA2": (mavlink2.MAVLINK_MSG_ID_VFR_HUD,),
    "EXTRA3": (mavlink2.MAVLINK_MSG_ID_EKF_STATUS_REPORT,),
    "RC_CHAN": (mavlink2.MAVLINK_MSG_ID_RC_CHANNELS,),
}
_GROUP_OF: Mapping[int, str] = {m: g for g, ids in STREAM_MESSAGES.items() for m in ids}
_STREAM_NAME: Mapping[int, str] = {sid: name for name, sid in STREAMS.items()}
ALWAYS_HZ: Mapping[int, float] = {mavlink2.MAVLINK_MSG_ID_HEARTBEAT: 1.0}


class TelemetryStreams:
    """The rate of every message on one port (`port` n: the SRn_ parameters)."""

    def __init__(self, params: ParamStore, port: int = 0,
                 overrides_hz: Mapping[int, float] | None = None) -> None:
        self.params = params
        self.port = port
        self._initial_overrides = dict(overrides_hz or {})
        self._override_s: dict[int, float] = {}
        self._next_due_s: dict[int, float] = {}

    def reset(self, now_s: float) -> None:
        """Boot: message-interval overrides are gone; the SRn_ values stay."""
        self._override_s = {
            k: (1.0 / v if v > 0 else 0.0) for k, v in self._initial_overrides.items()
        }
        self._next_due_s = {}
        for msg_id in self._known():
            self._next_due_s[msg_id] = now_s

    def _known(self) -> set[int]:
        return set(_GROUP_OF) | set(ALWAYS_HZ) | set(self._override_s)

    def group_rate_hz(self, group: str) -> float:
        return max(0.0, self.params.get(f"SR{self.port}_{group}", 0.0))

    def interval_s(self, msg_id: int) -> float:
        """The current interval (0: not sent)."""
        if msg_id in self._override_s:
            return self._override_s[msg_id]
        if msg_id in ALWAYS_HZ:
            return 1.0 / ALWAYS_HZ[msg_id]
        group = _GROUP_OF.get(msg_id)
        if group is None:
            return 0.0
        rate = self.group_rate_hz(group)
        return 1.0 / rate if rate > 0 else 0.0

    def set_interval(self, msg_id: int, interval_s: float | None, now_s: float) -> None:
        """An override (`None`: back to the group's rate; 0: stop)."""
        if interval_s is None:
            self._override_s.pop(msg_id, None)
        else:
            self._override_s[msg_id] = max(0.0, interval_s)
        self._next_due_s[msg_id] = now_s

    def request_data_stream(self, stream_id: int, rate_hz: float, now_s: float) -> list[str]:
        """REQUEST_DATA_STREAM: set the group's SRn_ (all groups for MAV_DATA_STREAM_ALL).
        Returns the parameter names changed."""
        rate = max(0.0, min(rate_hz, 50.0)) if math.isfinite(rate_hz) else 0.0
        if stream_id == mavlink2.MAV_DATA_STREAM_ALL:
            names = list(STREAMS)
        elif stream_id in _STREAM_NAME:
            names = [_STREAM_NAME[stream_id]]
        else:
            return []
        changed = []
        for name in names:
            param = f"SR{self.port}_{name}"
            if self.params.set(param, rate):
                changed.append(param)
            for msg_id in STREAM_MESSAGES.get(name, ()):
                self._next_due_s[msg_id] = now_s
        return changed

    def due(self, now_s: float) -> list[int]:
        """The messages to send now, each at most once per call; reschedules them."""
        out = []
        for msg_id in list(self._next_due_s):
            interval = self.interval_s(msg_id)
            due = self._next_due_s[msg_id]
            if interval <= 0:
                self._next_due_s[msg_id] = now_s  # sent at once if it is turned on
                continue
            if now_s < due:
                continue
            nxt = due + interval
            self._next_due_s[msg_id] = nxt if nxt > now_s else now_s + interval
            out.append(msg_id)
        return out


__all__ = ["ALWAYS_HZ", "STREAM_MESSAGES", "TelemetryStreams"]
