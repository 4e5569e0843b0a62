"""The flight folder: config, tlog and events, written without ever blocking the tick.

`records.root/2026-12-13T05-12-00Z/` (UTC start time; `-2`, `-3`... if taken) holds:

- `config.yaml`: the config the flight used, every key, as loaded (reloads to the same);
- `flight.tlog`: every MAVLink packet both ways (flyer.records.tlog);
- `events.jsonl`: what flyer did and decided (flyer.records.events);
- `summary.json`: written on a clean exit only; its absence says the flight was killed.

The 30 Hz path only appends: `packet_in`, `packet_out` and `event` take a lock for a list
append (well under a microsecond) and return. A writer thread hands the bytes to the OS
every `flush_interval_s` (0.25 s), so a SIGKILL loses at most that much and the
holdback below: what the OS holds survives the process.

The tlog is written in time order. A packet's time is when it arrived (the kernel's
stamp where the tick reads the link itself), but it is appended when it is read, up to a
period later, after packets flyer sent meanwhile. So the writer holds the newest
`TLOG_HOLDBACK_S` back, sorts, and writes the rest; a packet older than one already
written (a tick later than the holdback) gets that one's time and is counted
(`stats.stamps_raised`): tools that read the tlog (MAVExplorer, pymavlink's
mavlogfile) take its times to be monotonic.

A thread, not an executor job: a stalled disk can block it for as long as it likes and
neither the event loop nor the process exit waits for it.
Memory is bounded: past `max_pending_bytes` new records are dropped and counted
(`stats`), and the daemon's `monitor()` task says so once per episode.
"""

from __future__ import annotations

import asyncio
import bisect
import contextlib
import json
import math
import os
import threading
import time
from dataclasses import asdict, dataclass, fields, is_dataclass
from datetime import UTC, datetime
from pathlib import Path
from typing import Any

import structlog
import yaml
from pydantic import BaseModel

from flyer import __version__
from flyer.config import Config
from flyer.link.mavlink import MAVLinkMessage
from flyer.link.url import LinkUrl
from flyer.records.events import encode_event
from flyer.records.tlog import LINK_SENT, LINK_VEHICLE, encode_record, record_stamp, restamped

log = structlog.get_logger("flyer.records")

CONFIG_FILE, TLOG_FILE, EVENTS_FILE, SUMMARY_FILE = (
    "config.yaml", "flight.tlog", "events.jsonl", "summary.json",
)  # fmt: skip
FLUSH_INTERVAL_S = 0.25  # the brief: at least every 0.5 s (the tlog's holdback adds 0.1)
MAX_PENDING_BYTES = 16 << 20  # about a minute of a 30 Hz flight, if the disk stalls
EVENT_BYTES_ESTIMATE = 160  # an event line, for the memory bound (encoded in the thread)
CLOSE_TIMEOUT_S = 0.5
# Longer than a packet can wait unread: one period of a link the tick owns (20 Hz at the
# lowest, flyer.fixed_tick.TICK_READS_LINK_MIN_HZ), with room for a late tick.
TLOG_HOLDBACK_S = 0.1
# High-rate kinds are thinned to this period (s); every other kind is kept whole. The tlog
# keeps every setpoint and every telemetry packet anyway.
DECIMATE_S = {"input": 0.1, "reference": 0.1, "feedback": 0.1}


def flight_folder_name(t_unix_s: float) -> str:
    """`2026-12-13T05-12-00Z`: the UTC start time, sortable, no ':' (Windows, scp)."""
    return datetime.fromtimestamp(t_unix_s, UTC).strftime("%Y-%m-%dT%H-%M-%SZ")


def config_as_data(cfg: BaseModel) -> dict[str, Any]:
    """The config as YAML data: every key under its YAML name, link URLs as written."""
    out: dict[str, Any] = {}
    for name, info in type(cfg).model_fields.items():
        value = getattr(cfg, name)
        key = info.alias or name
        if isinstance(value, BaseModel):
            out[key] = config_as_data(value)
        elif isinstance(value, LinkUrl):
            out[key] = str(value)
        else:
            out[key] = value
    return out


@dataclass(slots=True)
class RecorderStats:
    packets: int = 0  # tlog records accepted
    events: int = 0
    decimated_events: int = 0  # high-rate events thinned on purpose (DECIMATE_S)
    dropped_packets: int = 0  # over the memory bound: the disk is not keeping up
    dropped_events: int = 0
    write_errors: int = 0  # OSError from the disk (full, gone); that batch is lost
    bytes_written: int = 0
    flushes: int = 0
    stamps_raised: int = 0  # tlog records older than one already written: given its time


class FlightRecorder:
    """One flight's folder. `open()` it, feed it from the tick, `close(summary)` at the end.

    Timestamps in the files are UNIX time: the monotonic `t_s` of flyer's messages plus
    the offset between the two clocks taken once at construction, so the files stay
    monotonic even if the wall clock is stepped mid-flight.
    """

    def __init__(
        self,
        cfg: Config,
        *,
        root: Path | None = None,
        flush_interval_s: float = FLUSH_INTERVAL_S,
        max_pending_bytes: int = MAX_PENDING_BYTES,
    ) -> None:
        self.cfg = cfg
        self.root = Path(cfg.records.root) if root is None else root
        self.flush_interval_s = flush_interval_s
        self.max_pending_bytes = max_pending_bytes
        self.started_unix_s = time.time()
        self._offset_s = self.started_unix_s - time.monotonic()
        self.folder: Path | None = None
        self.stats = RecorderStats()
        self._lock = threading.Lock()
        self._packets: list[bytes] = []
        self._held: list[bytes] = []  # tlog records newer than the holdback (writer thread)
        self._last_stamp = 0  # the newest tlog stamp written (writer thread)
        self._events: list[tuple[float, str, Any, dict[str, Any]]] = []
        self._pending_bytes = 0
        self._next_due_s: dict[str, float] = {}
        self._wake = threading.Event()
        self._closing = False
        self._summary: dict[str, Any] | None = None
        self._thread: threading.Thread | None = None
        self._tlog: Any = None
        self._events_file: Any = None
        self._target_system = cfg.vehicle.target_system

    # ------------------------------------------------------------ lifecycle
    def open(self) -> Path:
        """Make the folder, write config.yaml, open the logs, start the writer thread.

        Raises OSError (the caller flies on without records and says why)."""
        self.root.mkdir(parents=True, exist_ok=True)
        base = flight_folder_name(self.started_unix_s)
        for n in range(1, 1000):
            folder = self.root / (base if n == 1 else f"{base}-{n}")
            try:
                folder.mkdir()  # exclusive: two flyers starting in one second both get one
                break
            except FileExistsError:
                continue
        else:
            raise FileExistsError(f"{self.root / base}: too many flights in one second")
        self.folder = folder
        text = yaml.safe_dump(config_as_data(self.cfg), sort_keys=False)
        (folder / CONFIG_FILE).write_text(f"# the config of this flight, as loaded\n{text}")
        self._tlog = open(folder / TLOG_FILE, "ab")  # closed by the writer thread
        self._events_file = open(folder / EVENTS_FILE, "ab")
        self.event(
            "start",
            flyer=__version__,
            folder=folder.name,
            monotonic_s=round(time.monotonic(), 6),
            controller_mode=self.cfg.controller.mode,
            vehicle_link=str(self.cfg.vehicle.link),
        )
        self._thread = threading.Thread(target=self._run, name="flyer-records", daemon=True)
        self._thread.start()
        return folder

    def close(self, summary: dict[str, Any] | None = None, error: str | None = None) -> None:
        """Flush, write summary.json (when given), close; bounded in time. A clean exit
        has a summary and no `error` (what ended the flight when a task failed)."""
        if self._closing:
            return
        if error is None:
            self.event("stop", clean=summary is not None)
        else:
            self.event("stop", clean=False, error=error[:500])
        self._summary = summary
        self._closing = True
        self._wake.set()
        thread = self._thread
        if thread is not None:
            thread.join(CLOSE_TIMEOUT_S)
            if thread.is_alive():
                log.warning("records: the disk did not take the last data in time",
                            folder=str(self.folder))  # fmt: skip

    def unix_s(self, t_s: float) -> float:
        """A monotonic time as the UNIX time written in the files."""
        return t_s + self._offset_s

    # ------------------------------------------------- the tick's side: append only
    def packet_in(self, msg: MAVLinkMessage, t_rx_s: float) -> None:
        """A packet from the vehicle (every one, before any filtering), raw as received."""
        try:
            self._append_packet(
                encode_record(t_rx_s + self._offset_s, msg.get_msgbuf(), LINK_VEHICLE)
            )
            if msg.get_type() == "STATUSTEXT":
                self.event("statustext", t_s=t_rx_s, text=msg.text, severity=msg.severity,
                           system=msg.get_srcSystem())  # fmt: skip
        except Exception:  # a recorder must never break the link it listens to
            self.stats.dropped_packets += 1

    def packet_out(self, data: bytes, t_s: float) -> None:
        """Bytes flyer wrote to the vehicle link: one call per packet."""
        self._append_packet(encode_record(t_s + self._offset_s, bytes(data), LINK_SENT))

    def _append_packet(self, record: bytes) -> None:
        with self._lock:
            if self._pending_bytes + len(record) > self.max_pending_bytes or self._closing:
                self.stats.dropped_packets += 1
                return
            self._packets.append(record)
            self._pending_bytes += len(record)
            self.stats.packets += 1

    def event(self, kind: str, data: Any = None, /, *, t_s: float | None = None,
              **fields: Any) -> None:  # fmt: skip
        """One line of the events log; only appends (the writer thread encodes it).

        `data` is an optional message dataclass (PaddleSample, AttitudeRef,
        VelocityCommand, FeedbackFrame...): its fields go in the line and its `t_s` is the
        event's time. Otherwise `t_s` (monotonic), or now. input, reference and feedback
        are thinned to 10 Hz (DECIMATE_S)."""
        if t_s is None:
            t_s = getattr(data, "t_s", None) if data is not None else None
            if t_s is None or not math.isfinite(t_s):
                t_s = time.monotonic()
        period_s = DECIMATE_S.get(kind)
        if period_s is not None:
            due_s = self._next_due_s.get(kind, -math.inf)
            if t_s < due_s:
                self.stats.decimated_events += 1
                return
            # 0.9: a 30 Hz tick 0.1 s later is due even if it comes a little early
            self._next_due_s[kind] = t_s + 0.9 * period_s
        with self._lock:
            if (self._pending_bytes + EVENT_BYTES_ESTIMATE > self.max_pending_bytes
                    or (self._closing and kind != "stop")):  # fmt: skip
                self.stats.dropped_events += 1
                return
            self._events.append((t_s + self._offset_s, kind, data, fields))
            self._pending_bytes += EVENT_BYTES_ESTIMATE
            self.stats.events += 1

    # ------------------------------------------------------------ the writer
    def _run(self) -> None:
        try:
            while not self._closing:
                self._wake.wait(self.flush_interval_s)
                self._drain()
            self._drain(final=True)
            if self._summary is not None and self.folder is not None:
                self._write_summary(self._summary)
        finally:
            for f in (self._tlog, self._events_file):
                with contextlib.suppress(OSError):
                    f.close()

    def _drain(self, final: bool = False) -> None:
        with self._lock:
            packets, self._packets = self._packets, []
            events, self._events = self._events, []
            self._pending_bytes = 0
            # what is appended from now on was read from now on: the holdback counts from here
            now_unix_s = self.unix_s(time.monotonic())
        if packets or self._held:
            packets = self._in_time_order(packets, None if final else now_unix_s)
            if packets:
                self._write(self._tlog, b"".join(packets))
        if events:
            lines = []
            for t_unix_s, kind, data, extra in events:
                merged = _fields(data)
                merged.update(extra)
                lines.append(encode_event(t_unix_s, kind, merged))
            self._write(self._events_file, b"".join(lines))
        self.stats.flushes += 1

    def _in_time_order(self, packets: list[bytes], now_unix_s: float | None) -> list[bytes]:
        """The records to write now, in time order; those newer than the holdback before
        `now_unix_s` (the batch's taking) held for the next, unless None (the last)."""
        packets = self._held + packets
        packets.sort(key=record_stamp)  # stable: one stamp keeps the order of appends
        self._held = []
        if now_unix_s is not None:
            cut = int((now_unix_s - TLOG_HOLDBACK_S) * 1e6)
            keep = bisect.bisect_right(packets, cut, key=record_stamp)
            packets, self._held = packets[:keep], packets[keep:]
        last = self._last_stamp
        for i, record in enumerate(packets):
            stamp = record_stamp(record)
            if stamp < last:  # read after the holdback: the previous write's time
                if stamp >> 2 < last >> 2:  # (not a mere link number within one stamp)
                    self.stats.stamps_raised += 1
                packets[i] = record = restamped(record, last)
                stamp = record_stamp(record)
            last = stamp
        self._last_stamp = last
        return packets

    def _write(self, f: Any, data: bytes) -> None:
        try:
            f.write(data)
            f.flush()  # to the OS: survives a SIGKILL of this process
            self.stats.bytes_written += len(data)
        except (OSError, ValueError):  # ValueError: file already closed
            self.stats.write_errors += 1

    def _write_summary(self, summary: dict[str, Any]) -> None:
        assert self.folder is not None
        out = {**summary, "records": asdict(self.stats)}
        tmp = self.folder / (SUMMARY_FILE + ".tmp")
        try:
            tmp.write_text(json.dumps(out, indent=2, default=str) + "\n")
            os.replace(tmp, self.folder / SUMMARY_FILE)
        except OSError:
            self.stats.write_errors += 1

    # ---------------------------------------------------- the asyncio side
    async def monitor(self, interval_s: float = 1.0) -> None:
        """A TaskGroup task: say once per episode when records are being lost."""
        lost_before = 0
        losing = False
        while True:
            await asyncio.sleep(interval_s)
            s = self.stats
            lost = s.dropped_packets + s.dropped_events + s.write_errors
            if lost > lost_before and not losing:
                losing = True
                log.warning("records: losing data (disk full or stalled?)",
                            dropped_packets=s.dropped_packets, dropped_events=s.dropped_events,
                            write_errors=s.write_errors, folder=str(self.folder))  # fmt: skip
            elif lost == lost_before and losing:
                losing = False
                log.info("records: writing again", folder=str(self.folder))
            lost_before = lost


def _fields(data: Any) -> dict[str, Any]:
    """A message dataclass's fields, without its monotonic `t_s` (the line has `t`)."""
    if data is None:
        return {}
    if is_dataclass(data) and not isinstance(data, type):
        return {f.name: getattr(data, f.name) for f in fields(data) if f.name != "t_s"}
    if isinstance(data, dict):
        return dict(data)
    return {"value": data}


def open_recorder(cfg: Config) -> FlightRecorder | None:
    """The flight's recorder, or None when records are off or the folder cannot be made
    (said once: records never keep a vehicle on the ground)."""
    if not cfg.records.enabled:
        return None
    recorder = FlightRecorder(cfg)
    try:
        folder = recorder.open()
    except OSError as exc:
        log.warning(
            "records: flying without a flight folder",
            root=cfg.records.root,
            reason=exc.strerror or str(exc),
        )
        return None
    log.info("recording", folder=str(folder))
    return recorder
