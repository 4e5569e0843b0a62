"""What a recorded flight was, from its folder: `summarise_flight(folder) -> dict`.

Everything comes from the files (flight.tlog, events.jsonl, config.yaml), so it works on
a flight killed mid-air (no summary.json) and on a tlog from another ground station put
in a folder of its own. From the tlog: duration, distance (LOCAL_POSITION_NED steps),
altitude range (GLOBAL_POSITION_INT relative altitude, while flyer steered when the
events say when), speeds, vehicle modes, commands and their COMMAND_ACKs, round-trip
times of TIMESYNC exchanges, packet loss from sequence gaps (MAVProxy's formula,
100 * lost / (received + lost), per sending system and component). From the events:
phases, failsafes, latency statistics, statustexts.

`FlightDigest` is the pure accumulator (records and events in, a dict out);
`summarise_flight` is the file side.
"""

from __future__ import annotations

import json
import math
import statistics
from collections import Counter
from collections.abc import Iterable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import yaml
from pymavlink.dialects.v20 import ardupilotmega as mavlink2

from flyer.records.events import EventsCounters, read_events
from flyer.records.tlog import (
    LINK_SENT,
    TlogCounters,
    TlogRecord,
    decode_packet,
    iter_tlog_records,
)
from flyer.records.writer import CONFIG_FILE, EVENTS_FILE, SUMMARY_FILE, TLOG_FILE
from flyer.vehicle.modes import heartbeat_mode_name
from flyer.vehicle.session import RADIO_SYSID, RESULT_NAMES

MAX_CONFIG_BYTES = 1 << 20
MAX_STEP_M = 100.0  # a jump this large is a reset of the vehicle's origin (as FlightStats)
MAX_LISTED = 20  # statustexts, failsafes: the first ones

_SETPOINT_ID = mavlink2.MAVLINK_MSG_ID_SET_POSITION_TARGET_LOCAL_NED
_DECODED = frozenset({
    mavlink2.MAVLINK_MSG_ID_HEARTBEAT,
    mavlink2.MAVLINK_MSG_ID_LOCAL_POSITION_NED,
    mavlink2.MAVLINK_MSG_ID_GLOBAL_POSITION_INT,
    mavlink2.MAVLINK_MSG_ID_VFR_HUD,
    mavlink2.MAVLINK_MSG_ID_TIMESYNC,
    mavlink2.MAVLINK_MSG_ID_COMMAND_LONG,
    mavlink2.MAVLINK_MSG_ID_COMMAND_ACK,
})  # fmt: skip
_CMD_BY_ID = {k: v.name for k, v in mavlink2.enums["MAV_CMD"].items()}


class NotAFlight(ValueError):
    """The folder is not a flight folder; the message says why, in one line."""


def _header(packet: bytes) -> tuple[int, int, int]:
    """(seq, system, component) from a packet's header."""
    if packet[0] == mavlink2.PROTOCOL_MARKER_V2:
        return packet[4], packet[5], packet[6]
    return packet[2], packet[3], packet[4]


def _round(x: float, nd: int = 3) -> float | None:
    return round(x, nd) if math.isfinite(x) else None


@dataclass(slots=True)
class _Loss:
    last_seq: int = -1
    received: int = 0
    lost: int = 0


@dataclass
class FlightDigest:
    """Fold in events first (`add_event`), then tlog records (`add_record`); `result()`."""

    target_system: int = 1
    controller_mode: str | None = None
    first_t: float = math.inf
    last_t: float = -math.inf
    # events
    phases: list[tuple[float, str]] = field(default_factory=list)
    failsafes: list[dict[str, Any]] = field(default_factory=list)
    failsafe_count: int = 0
    latency_events: list[dict[str, Any]] = field(default_factory=list)
    statustexts: list[str] = field(default_factory=list)
    event_kinds: Counter[str] = field(default_factory=Counter)
    clean_stop: bool | None = None
    stop_error: str | None = None  # what ended it, when a task failed
    # tlog
    packets_in: int = 0
    packets_out: int = 0
    by_type_in: Counter[str] = field(default_factory=Counter)
    setpoints_sent: int = 0
    first_setpoint_t: float = math.nan
    last_setpoint_t: float = math.nan
    distance_m: float = 0.0
    positions: int = 0  # LOCAL_POSITION_NED samples of the vehicle (0: no track, no distance)
    alt_min_m: float = math.inf
    alt_max_m: float = -math.inf
    alt_max_any_m: float = -math.inf
    speed_sum: float = 0.0
    speed_n: int = 0
    speed_max: float = -math.inf  # none heard: unknown, not 0
    modes: list[str] = field(default_factory=list)
    armed_t: float = math.nan
    commands: dict[str, dict[str, Any]] = field(default_factory=dict)
    rtt_ms: list[float] = field(default_factory=list)
    _last_pos: tuple[float, float, float] | None = None
    _timesync_out: dict[int, float] = field(default_factory=dict)
    _loss: dict[tuple[int, int], _Loss] = field(default_factory=dict)
    _mode: tuple[int, bool] | None = None
    _steer: list[tuple[float, float]] | None = None
    _last_alt_m: float = math.nan

    # --------------------------------------------------------------- events
    def add_event(self, ev: dict[str, Any]) -> None:
        t, kind = float(ev["t"]), ev["kind"]
        self._span(t)
        self.event_kinds[kind] += 1
        if kind == "phase" and isinstance(ev.get("phase"), str):
            self.phases.append((t, ev["phase"]))
        elif kind == "failsafe":
            self.failsafe_count += 1
            if len(self.failsafes) < MAX_LISTED:
                self.failsafes.append({k: v for k, v in ev.items() if k != "kind"})
        elif kind == "latency":
            self.latency_events.append(ev)
        elif kind == "statustext":
            text = str(ev.get("text", ""))
            if text not in self.statustexts and len(self.statustexts) < MAX_LISTED:
                self.statustexts.append(text)
        elif kind == "start" and self.controller_mode is None:
            mode = ev.get("controller_mode")
            self.controller_mode = mode if isinstance(mode, str) else None
        elif kind == "stop":
            self.clean_stop = bool(ev.get("clean"))
            error = ev.get("error")
            self.stop_error = str(error)[:500] if error is not None else None

    def _steering_intervals(self) -> list[tuple[float, float]] | None:
        if self._steer is None and self.phases:
            spans = []
            for i, (t, phase) in enumerate(self.phases):
                if phase == "steer":
                    end = self.phases[i + 1][0] if i + 1 < len(self.phases) else math.inf
                    spans.append((t, end))
            self._steer = spans
        return self._steer

    def _counts(self, t: float) -> bool:
        """Whether a sample at `t` is part of the flight proper: while flyer steered, or
        (no phase events: another ground station's tlog) while above 0.5 m."""
        spans = self._steering_intervals()
        if spans is None:
            return self._last_alt_m > 0.5
        return any(a <= t < b for a, b in spans)

    # ---------------------------------------------------------------- tlog
    def add_record(self, rec: TlogRecord, msg: Any | None) -> None:
        t = rec.t_unix_s
        self._span(t)
        msgid = rec.msgid
        if rec.link == LINK_SENT:
            self.packets_out += 1
            if msgid == _SETPOINT_ID:
                self.setpoints_sent += 1
                if math.isnan(self.first_setpoint_t):
                    self.first_setpoint_t = t
                self.last_setpoint_t = t
            if msg is not None:
                self._sent(t, msg)
            return
        self.packets_in += 1
        seq, sysid, compid = _header(rec.packet)
        if sysid != RADIO_SYSID:  # a SiK radio's own packets are not the vehicle's
            loss = self._loss.setdefault((sysid, compid), _Loss())
            if loss.last_seq >= 0:
                gap = (seq - loss.last_seq - 1) % 256
                if gap < 128:  # a larger "gap" is a reordering or a restart, not loss
                    loss.lost += gap
            loss.last_seq = seq
            loss.received += 1
        if msg is None:
            return
        kind = msg.get_type()
        self.by_type_in[kind] += 1
        if sysid != self.target_system:
            return
        if kind == "LOCAL_POSITION_NED":
            pos = (msg.x, msg.y, msg.z)
            if all(math.isfinite(v) for v in pos):
                self.positions += 1
                if self._last_pos is not None:
                    step = math.dist(pos, self._last_pos)
                    if step < MAX_STEP_M:
                        self.distance_m += step
                self._last_pos = pos
        elif kind == "GLOBAL_POSITION_INT":
            alt = self._last_alt_m = msg.relative_alt / 1000.0
            self.alt_max_any_m = max(self.alt_max_any_m, alt)
            if self._counts(t):
                self.alt_min_m = min(self.alt_min_m, alt)
                self.alt_max_m = max(self.alt_max_m, alt)
        elif kind == "VFR_HUD":
            if self._counts(t) and math.isfinite(msg.groundspeed):
                self.speed_sum += msg.groundspeed
                self.speed_n += 1
            if math.isfinite(msg.groundspeed):
                self.speed_max = max(self.speed_max, msg.groundspeed)
        elif kind == "HEARTBEAT" and msg.type != mavlink2.MAV_TYPE_GCS:
            armed = bool(msg.base_mode & mavlink2.MAV_MODE_FLAG_SAFETY_ARMED)
            state = (int(msg.custom_mode), armed)
            if state != self._mode:
                self._mode = state
                name = heartbeat_mode_name(msg.autopilot, state[0])  # PX4's: POSCTL, OFFBOARD
                if not self.modes or self.modes[-1] != name:
                    self.modes.append(name)
                if armed and math.isnan(self.armed_t):
                    self.armed_t = t
        elif kind == "TIMESYNC" and msg.tc1 != 0:
            sent_t = self._timesync_out.pop(int(msg.ts1), None)
            if sent_t is not None and t >= sent_t:
                self.rtt_ms.append((t - sent_t) * 1000.0)
        elif kind == "COMMAND_ACK":
            name = _CMD_BY_ID.get(msg.command, str(msg.command))
            entry = self.commands.setdefault(name, {"sent": 0, "results": Counter()})
            entry["results"][RESULT_NAMES.get(msg.result, str(msg.result))] += 1

    def _sent(self, t: float, msg: Any) -> None:
        kind = msg.get_type()
        if kind == "TIMESYNC" and msg.tc1 == 0:
            if len(self._timesync_out) > 10_000:  # never answered: keep memory bounded
                self._timesync_out.clear()
            self._timesync_out[int(msg.ts1)] = t
        elif kind == "COMMAND_LONG":
            name = _CMD_BY_ID.get(msg.command, str(msg.command))
            entry = self.commands.setdefault(name, {"sent": 0, "results": Counter()})
            entry["sent"] += 1

    def _span(self, t: float) -> None:
        if t < self.first_t:
            self.first_t = t
        if t > self.last_t:
            self.last_t = t

    # -------------------------------------------------------------- result
    def result(self) -> dict[str, Any]:
        duration = self.last_t - self.first_t if self.last_t >= self.first_t else 0.0
        phase_s: dict[str, float] = {}
        for i, (t, phase) in enumerate(self.phases):
            end = self.phases[i + 1][0] if i + 1 < len(self.phases) else self.last_t
            phase_s[phase] = phase_s.get(phase, 0.0) + max(0.0, end - t)
        sp_span = self.last_setpoint_t - self.first_setpoint_t
        loss = {
            f"{s}/{c}": {
                "received": v.received,
                "lost": v.lost,
                "loss_pct": _round(100.0 * v.lost / (v.received + v.lost), 2),
            }
            for (s, c), v in sorted(self._loss.items())
            if v.received
        }
        rtt = sorted(self.rtt_ms)
        return {
            "start_unix_s": _round(self.first_t, 6),
            "duration_s": _round(duration),
            "controller_mode": self.controller_mode,
            "distance_m": _round(self.distance_m, 1) if self.positions else None,
            "altitude_min_m": _round(self.alt_min_m, 2),
            "altitude_max_m": _round(self.alt_max_m, 2),
            "altitude_max_any_m": _round(self.alt_max_any_m, 2),
            "altitude_basis": "steering" if self._steer is not None else "airborne",
            "mean_speed_mps": _round(self.speed_sum / self.speed_n, 2) if self.speed_n else None,
            "max_speed_mps": _round(self.speed_max, 2),
            "phases_s": {k: round(v, 2) for k, v in phase_s.items()},
            "vehicle_modes": list(self.modes),
            "setpoints_sent": self.setpoints_sent,
            "setpoint_rate_hz": (
                _round((self.setpoints_sent - 1) / sp_span, 2) if sp_span > 0 else None
            ),
            "commands": {
                name: {"sent": e["sent"], "results": dict(e["results"])}
                for name, e in sorted(self.commands.items())
            },
            "latency": {
                "timesync_rtt_ms": {
                    "n": len(rtt),
                    "median": _round(statistics.median(rtt)) if rtt else None,
                    "p95": _round(rtt[min(len(rtt) - 1, int(0.95 * len(rtt)))]) if rtt else None,
                    "max": _round(rtt[-1]) if rtt else None,
                },
                "last_reported": (
                    {k: v for k, v in self.latency_events[-1].items() if k != "kind"}
                    if self.latency_events
                    else None
                ),
                "reports": len(self.latency_events),
            },
            "link_loss": loss,
            "failsafes": {"count": self.failsafe_count, "first": list(self.failsafes)},
            "statustexts": list(self.statustexts),
            "packets": {
                "from_vehicle": self.packets_in,
                "sent": self.packets_out,
                "by_type_from_vehicle": dict(self.by_type_in.most_common()),
            },
            "events": dict(self.event_kinds),
        }


def _read_summary(path: Path) -> tuple[dict[str, Any] | None, str]:
    """(summary.json's object, or None; "ok", "missing" or "unreadable (why)")."""
    try:
        if not path.is_file():
            return None, "missing"
        if path.stat().st_size > MAX_CONFIG_BYTES:
            return None, "unreadable (too large for a summary)"
        data = json.loads(path.read_text(encoding="utf-8"))
    except (OSError, ValueError, UnicodeDecodeError) as exc:
        return None, f"unreadable ({type(exc).__name__})"
    if not isinstance(data, dict):
        return None, "unreadable (not a JSON object)"
    return data, "ok"


def _load_config(path: Path) -> dict[str, Any]:
    """The flight's config.yaml as plain data; {} if absent or unreadable (the tlog and
    events are what matter: a config from another flyer version need not validate)."""
    try:
        if path.stat().st_size > MAX_CONFIG_BYTES:
            return {}
        data = yaml.safe_load(path.read_text(encoding="utf-8"))
    except (OSError, yaml.YAMLError, UnicodeDecodeError, ValueError):
        return {}
    return data if isinstance(data, dict) else {}


def _dig(data: dict[str, Any], *keys: str) -> Any:
    for k in keys:
        if not isinstance(data, dict):
            return None
        data = data.get(k)  # type: ignore[assignment]
    return data


def summarise_flight(folder: str | Path) -> dict[str, Any]:
    """The summary of the flight in `folder`. Raises NotAFlight (one line) when the folder
    is not a flight; OSError only if a file of it cannot be read."""
    folder = Path(folder)
    if not folder.exists():
        raise NotAFlight(f"{folder}: no such folder")
    if not folder.is_dir():
        raise NotAFlight(f"{folder}: not a folder (a flight is a folder with {TLOG_FILE})")
    tlog, events = folder / TLOG_FILE, folder / EVENTS_FILE
    if not tlog.is_file() and not events.is_file():
        raise NotAFlight(f"{folder}: not a flight folder (no {TLOG_FILE} or {EVENTS_FILE})")
    cfg = _load_config(folder / CONFIG_FILE)
    target = _dig(cfg, "vehicle", "target_system")
    mode = _dig(cfg, "controller", "mode")
    digest = FlightDigest(
        target_system=target if isinstance(target, int) else 1,
        controller_mode=mode if isinstance(mode, str) else None,
    )
    ev_counters, tl_counters = EventsCounters(), TlogCounters()
    if events.is_file():
        for ev in read_events(events, counters=ev_counters):
            digest.add_event(ev)
    if tlog.is_file():
        mav = mavlink2.MAVLink(None)
        for rec in iter_tlog_records(tlog, tl_counters):
            msg = None
            if rec.msgid in _DECODED:
                msg = decode_packet(mav, rec)
                if msg is None:
                    tl_counters.bad_packets += 1
            digest.add_record(rec, msg)
    out = {"folder": str(folder), **digest.result()}
    summary, out["summary_file"] = _read_summary(folder / SUMMARY_FILE)
    # a summary written, and no stop event that says a failure ended the flight (the
    # daemon writes the summary on its way out either way)
    out["clean_exit"] = summary is not None and digest.clean_stop is not False
    # the whole flight's figures, as the daemon's closing line gave them (the events'
    # last report is only the last status line's window)
    out["latency"]["flight"] = (
        {k: summary.get(k) for k in ("hand_to_vehicle_ms", "vehicle_to_platform_ms")}
        if summary is not None else None
    )
    out["stop_error"] = digest.stop_error
    out["files"] = {
        "tlog_bytes": tlog.stat().st_size if tlog.is_file() else None,
        "tlog_records": tl_counters.records,
        "tlog_bad_packets": tl_counters.bad_packets,
        "tlog_skipped_bytes": tl_counters.skipped_bytes,
        "tlog_truncated_bytes": tl_counters.truncated_bytes,
        "events": ev_counters.events,
        "events_bad_lines": ev_counters.bad_lines,
        "events_truncated_bytes": ev_counters.truncated_bytes,
    }
    return out


def iter_summary_rows(s: dict[str, Any]) -> Iterable[tuple[str, str]]:
    """(label, value) rows for a terminal table."""

    def num(v: Any, unit: str = "") -> str:
        return "-" if v is None else f"{v:g}{unit}" if isinstance(v, float) else f"{v}{unit}"

    rtt = s["latency"]["timesync_rtt_ms"]
    yield "folder", s["folder"]
    if s["clean_exit"]:
        yield "clean exit", "yes"
    elif s.get("stop_error"):
        yield "clean exit", f"no (ended by an error: {s['stop_error']})"
    elif s.get("summary_file", "missing") == "missing":
        yield "clean exit", "no (no summary.json: killed or crashed)"
    else:
        yield "clean exit", f"no (summary.json {s['summary_file']})"
    yield "duration", num(s["duration_s"], " s")
    yield "controller mode", s["controller_mode"] or "-"
    yield "distance", num(s["distance_m"], " m")
    yield (
        f"altitude ({s['altitude_basis']})",
        (f"{num(s['altitude_min_m'])} .. {num(s['altitude_max_m'], ' m')}"),
    )
    # the mean over the same span as the altitude, the max over the whole flight
    yield (f"speed mean ({s['altitude_basis']}) / max",
           f"{num(s['mean_speed_mps'])} / {num(s['max_speed_mps'], ' m/s')}")
    yield "phases", ", ".join(f"{k} {v:g} s" for k, v in s["phases_s"].items()) or "-"
    yield "vehicle modes", " -> ".join(s["vehicle_modes"]) or "-"
    yield "setpoints sent", f"{s['setpoints_sent']} ({num(s['setpoint_rate_hz'], ' Hz')})"
    for name, e in s["commands"].items():
        results = ", ".join(f"{k} {v}" for k, v in e["results"].items()) or "no answer"
        yield f"  {name}", f"sent {e['sent']}: {results}"
    yield (
        "TIMESYNC round trip",
        (
            f"median {num(rtt['median'], ' ms')}, p95 {num(rtt['p95'], ' ms')}, "
            f"max {num(rtt['max'], ' ms')} (n {rtt['n']})"
            if rtt["n"]
            else "-"
        ),
    )
    if s["latency"].get("flight"):
        yield "latency (flyer, flight)", ", ".join(
            f"{k} {num(v)}" for k, v in s["latency"]["flight"].items())
    if s["latency"]["last_reported"]:
        last = s["latency"]["last_reported"]
        yield "latency (last status)", ", ".join(f"{k} {v}" for k, v in last.items()
                                                  if k != "t")
    for link, v in s["link_loss"].items():
        yield (
            f"loss from {link}",
            f"{num(v['loss_pct'], ' %')} ({v['lost']} of {v['received'] + v['lost']})",
        )
    yield "failsafes", str(s["failsafes"]["count"])
    for fs in s["failsafes"]["first"]:
        yield "", ", ".join(f"{k} {v}" for k, v in fs.items() if k != "t")
    for text in s["statustexts"]:
        yield "vehicle said", text
    f = s["files"]
    yield (
        "records",
        (
            f"{f['tlog_records']} tlog records, {f['events']} events"
            + (f", {f['tlog_bad_packets']} bad packets" if f["tlog_bad_packets"] else "")
            + (f", {f['events_bad_lines']} bad event lines" if f["events_bad_lines"] else "")
            + (", torn end" if f["tlog_truncated_bytes"] or f["events_truncated_bytes"] else "")
        ),
    )


# ------------------------------------------------------------ flyer replay FLIGHT --view
_TIMELINE_TYPES = ("LOCAL_POSITION_NED", "ATTITUDE", "GLOBAL_POSITION_INT", "HEARTBEAT",
                   "HOME_POSITION")
_TIMELINE_EVENTS = ("phase", "input", "feedback", "command", "latency", "failsafe", "waypoint")


def flight_timeline(folder: str | Path) -> tuple[dict[str, Any], dict[str, Any]]:
    """(timeline, config data) of the flight in `folder` for the view: its frames at 10 Hz
    (flyer.view.timeline) from the tlog and the events, merged in time order. Raises
    NotAFlight (one line) as `summarise_flight` does; OSError if a file cannot be read."""
    import heapq

    from flyer.records.tlog import read_tlog
    from flyer.view.timeline import Timeline

    folder = Path(folder)
    if not folder.is_dir():
        raise NotAFlight(f"{folder}: no such flight folder")
    tlog, events = folder / TLOG_FILE, folder / EVENTS_FILE
    if not tlog.is_file():
        raise NotAFlight(f"{folder}: not a flight folder (no {TLOG_FILE})")
    cfg = _load_config(folder / CONFIG_FILE)
    target = _dig(cfg, "vehicle", "target_system")
    timeline = Timeline(target_system=target if isinstance(target, int) else 1)
    messages = ((t, 0, msg) for t, msg in read_tlog(tlog, _TIMELINE_TYPES)
                if getattr(msg, "_link", 0) != LINK_SENT)
    evs = ((ev["t"], 1, ev) for ev in (read_events(events, _TIMELINE_EVENTS)
                                       if events.is_file() else ())
           if isinstance(ev.get("t"), int | float))
    for t_unix_s, source, item in heapq.merge(messages, evs, key=lambda x: (x[0], x[1])):
        if source == 0:
            timeline.add_message(t_unix_s, item)
        else:
            timeline.add_event(item)
    if not timeline.frames:
        raise NotAFlight(f"{folder}: its tlog has no LOCAL_POSITION_NED to show")
    return timeline.result(), cfg
