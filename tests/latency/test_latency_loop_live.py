"""The loop's latency as flyer shows it in flight, against the same flight's truth.

The daemon flies the scripted figure-8 through the emulated SiK pair (`vehicle.link:
sim`, `sim.radio.enabled`, as configs/sim-radio.yaml). The truth is what the two ends
recorded, on the one monotonic clock they share in one process:

- hand -> vehicle: for every setpoint built from the person's input, the simulated
  vehicle's receive time (matched by MAVLink sequence to the bytes the daemon wrote)
  minus the input sample's arrival;
- vehicle -> platform: for every ATTITUDE and LOCAL_POSITION_NED (what the platform
  shows), the first platform frame after its arrival minus the moment the vehicle
  stamped it (its boot time plus time_boot_ms).

What is judged is what the person is shown: each status line's `hand_vehicle_ms` and
`vehicle_platform_ms`, and the summary's, against the median of the truth of the
flight so far. Nothing is judged in milliseconds of the wall clock: a loaded machine
makes the truth and the estimate longer together.

The bounds, stated (docs/latency.md, "The loop's latency in flight"): each figure within
three of its own standard errors plus 10 % of the truth while the stream fits the radio.
The standard error is the sampling's: the estimate rests on the TIMESYNC probes (one a
second, up to 64 a window) whose legs spread over the whole TDM cycle (20-200 ms at
stock), so the window's median and the offset's mean carry ~7-10 % of a leg (the
summary gives it: `link_se_ms`). The 10 % is what the probes cannot see: a setpoint is
not a probe (37 bytes longer), and the answers wait behind the telemetry in the air
radio a little more than the probes behind the setpoints (3 ms on average in 15 flights).
With the uplink overloaded, the down leg within 25 % beyond its standard errors: the
ground radio's standing queue is measured (txbuf), the air radio's turn-taking is not.
"""

import asyncio
import bisect
import contextlib
import math
import re
import statistics
import time
from dataclasses import dataclass, field
from typing import Any

import pytest
from flight_windows import until_steering

from flyer.commands.run import _print_summary
from flyer.daemon import Daemon
from flyer.latency.oneway import MIN_PROBES, OFFSET_PROBES
from flyer.latest import Latest
from flyer.sim.arducopter import SimVehicle
from flyer.view.state import live_frame

STEER_TIMEOUT_S = 120.0  # only a guard against a flight that never starts
SETPOINT_MSGID = 84  # SET_POSITION_TARGET_LOCAL_NED
PLATFORM_STATE = (30, 32)  # ATTITUDE, LOCAL_POSITION_NED
FITS_SHARE = 0.10  # beyond three standard errors (the test's docstring says why)
OVERLOAD_DOWN_SHARE = 0.25


class _Frames(Latest):
    """The daemon's feedback holder, with the time each platform frame was made."""

    def __init__(self) -> None:
        super().__init__()
        self.made_s: list[float] = []

    def put(self, value: Any, t_s: float) -> None:
        self.made_s.append(time.monotonic())
        super().put(value, t_s)


@dataclass
class Record:
    written: list[tuple[int, float, float | None]] = field(default_factory=list)  # seq, t, input
    received: dict[int, list[float]] = field(default_factory=dict)  # vehicle: seq -> rx times
    stamped: list[tuple[int, float]] = field(default_factory=list)  # (time_boot_ms, t_rx)
    shown: list[tuple[float, int, dict[str, Any]]] = field(default_factory=list)  # status lines
    se_ms: list[tuple[float | None, float | None]] = field(default_factory=list)  # theirs
    views: list[dict[str, Any]] = field(default_factory=list)


def _instrument(daemon: Daemon, monkeypatch: pytest.MonkeyPatch) -> Record:
    rec = Record()
    real_rx = SimVehicle._on_message

    def vehicle_rx(vehicle: SimVehicle, msg: Any, t_s: float) -> None:
        if msg.get_msgId() == SETPOINT_MSGID:
            rec.received.setdefault(msg.get_seq(), []).append(t_s)
        real_rx(vehicle, msg, t_s)

    monkeypatch.setattr(SimVehicle, "_on_message", vehicle_rx)
    daemon.feedback = _Frames()
    using: list[float | None] = [None]
    real_send, real_out = daemon.setpoints.send, daemon._on_bytes_out
    real_packet = daemon._on_packet

    def send(cmd: Any, sample: Any = None) -> None:
        using[0] = sample.t_s if sample is not None else None
        try:
            real_send(cmd, sample)
        finally:
            using[0] = None

    def bytes_out(data: bytes, t_s: float) -> None:
        if len(data) > 10 and data[0] == 0xFD and data[7] | data[8] << 8 | data[9] << 16 == 84:
            rec.written.append((data[4], t_s, using[0]))
        real_out(data, t_s)

    def packet(msg: Any, t_s: float) -> None:
        if msg.get_msgId() in PLATFORM_STATE and msg.get_srcSystem() == 1:
            rec.stamped.append((msg.time_boot_ms, t_s))
        real_packet(msg, t_s)

    real_status = daemon.status

    def status() -> dict[str, Any]:
        line = real_status()
        s = daemon.session
        answered = s.latency.timesync.counters.answered if s else 0
        now_s = time.monotonic()
        rec.shown.append((now_s, answered, line))
        if s is not None:  # the standard errors of what the line shows (the summary has them)
            loop = s.latency.loop(now_s)
            rec.se_ms.append((loop.hand_to_vehicle.link_se_ms,
                              loop.vehicle_to_platform.link_se_ms))  # fmt: skip
        else:
            rec.se_ms.append((None, None))
        rec.views.append(live_frame(daemon, time.monotonic(), time.time()))
        return line

    daemon.setpoints.send = send  # type: ignore[method-assign]
    daemon._on_bytes_out = bytes_out  # type: ignore[method-assign]
    daemon._on_packet = packet  # type: ignore[method-assign]
    daemon.status = status  # type: ignore[method-assign]
    return rec


async def _fly(daemon: Daemon, seconds: float) -> tuple[dict[str, Any], float]:
    """Fly `seconds` after steering starts; the summary and when steering started."""
    stop = asyncio.Event()
    task = asyncio.create_task(daemon.run(stop))
    try:
        t_steer = await until_steering(daemon, task, STEER_TIMEOUT_S)
        await asyncio.sleep(seconds)
        assert not task.done(), "the daemon ended on its own"
        stop.set()
        return await asyncio.wait_for(task, 30.0), t_steer
    finally:
        stop.set()
        if not task.done():
            task.cancel()
            with contextlib.suppress(asyncio.CancelledError, Exception):
                await task


Samples = list[tuple[float, float]]


def _truth(daemon: Daemon, rec: Record) -> tuple[Samples, Samples]:
    """(when, seconds) of hand -> vehicle per setpoint, vehicle -> platform per state."""
    up = []
    for seq, t_w, t_in in rec.written:
        if t_in is None:
            continue
        rx = [t for t in rec.received.get(seq, []) if 0 <= t - t_w < 3.0]  # seq wraps at 256
        if rx:
            up.append((rx[0], rx[0] - t_in))
    frames = daemon.feedback.made_s  # type: ignore[attr-defined]
    boot_s = daemon.sim._boot_s
    down = []
    for tb_ms, t_rx in rec.stamped:
        i = bisect.bisect_left(frames, t_rx)
        if i < len(frames):
            down.append((t_rx, frames[i] - (boot_s + tb_ms / 1e3)))
    return up, down


def _errors(rec: Record, truth: Samples, leg: int, key: str, since_s: float, steer_s: float,
            share: float) -> list[tuple[float, ...]]:  # fmt: skip
    """(shown ms, truth ms, error ms, bound ms, s after the steering's start, the last 3 s'
    truth ms: for the report) of each status line after `since_s`, whose window of
    answers (the estimate's median is over the last OFFSET_PROBES) holds more answers of
    the steering than of before it (an overload starts with the steering: until then the
    median is the unloaded link's, by construction; one loaded run's line at the start of
    the overload read 242 ms against 1234), that
    shows a number while steering, the truth being the median of the flight's so far;
    the bound three standard errors of the line's figure (its probes' own spread) and
    `share` of the truth (what the probes cannot see: a setpoint is not a probe, the air
    radio's turn-taking is not the ground's)."""
    out = []
    before = max((answered for t, answered, _ in rec.shown if t <= steer_s), default=0)
    for (t, answered, line), se_ms in zip(rec.shown, rec.se_ms, strict=True):
        if t < since_s or not isinstance(line[key], int | float) or line["phase"] != "steer":
            continue
        if answered - before <= min(answered, OFFSET_PROBES) / 2:
            continue
        so_far = [v for when, v in truth if steer_s <= when <= t]
        recent = [v for when, v in truth if t - 3.0 <= when <= t]
        if len(so_far) >= 50 and len(recent) >= 10:  # still flying and heard
            true_ms = statistics.median(so_far) * 1e3
            bound_ms = 3 * (se_ms[leg] or 0.0) + share * true_ms
            out.append((line[key], true_ms, line[key] - true_ms, bound_ms, t - steer_s,
                        statistics.median(recent) * 1e3))
    return out


def _radio_config(make_config: Any, **overrides: Any) -> Any:
    base = {"vehicle": {"link": "sim", "telemetry_hz": 10},  # configs/sim-radio.yaml's
            "sim": {"radio": {"enabled": True, "seed": 3}}}  # fmt: skip
    for section, values in overrides.items():
        for k, v in values.items():
            if isinstance(v, dict):
                base.setdefault(section, {}).setdefault(k, {}).update(v)
            else:
                base.setdefault(section, {})[k] = v
    return make_config(**base)


def _judge(rec: Record, summary: dict[str, Any], truth: Any, steer_s: float,
           shares: tuple[float, float]) -> str:  # fmt: skip
    """Every status line judged, and the summary; the figures for the report."""
    since_s = steer_s + 20.0  # the probes' window holds 20 answers and more
    figures = []
    for leg, (key, name) in enumerate((("hand_vehicle_ms", "hand_to_vehicle"),
                                       ("vehicle_platform_ms", "vehicle_to_platform"))):
        samples = truth[leg]
        errs = _errors(rec, samples, leg, key, since_s, steer_s, shares[leg])
        assert len(errs) >= 10, (key, len(errs), rec.shown[-3:])
        worst = max(errs, key=lambda e: abs(e[2]) / e[1])
        final = summary[f"{name}_ms"]
        se_ms = summary["loop_latency"][name]["link_se_ms"]
        true_ms = statistics.median(v for t, v in samples if t >= steer_s) * 1e3
        before = max((answered for t, answered, _ in rec.shown if t <= steer_s), default=0)
        figures.append(
            f"{key}: {len(errs)} lines ({before} answers before the steering), median |error| "
            f"{statistics.median(abs(e[2]) / e[1] for e in errs):.1%}, worst "
            f"{worst[2] / worst[1]:+.1%} ({worst[0]} vs {worst[1]:.1f}, bound {worst[3]:.1f}, "
            f"at {worst[4]:.1f} s, the last 3 s' truth {worst[5]:.1f}); "
            f"summary {final} vs {true_ms:.1f} (se {se_ms})")
        assert all(abs(e[2]) <= e[3] for e in errs), figures
        assert isinstance(final, float), figures
        assert abs(final - true_ms) <= 3 * se_ms + shares[leg] * true_ms, figures
    return "; ".join(figures)


def _unknown_until_answered(rec: Record) -> None:
    """What shows before MIN_PROBES TIMESYNC answers is 'unknown', never a number."""
    early = [line for _, answered, line in rec.shown if answered < MIN_PROBES]
    assert early, "no status line before the answers came"
    assert all(ln["hand_vehicle_ms"] == "unknown" and ln["vehicle_platform_ms"] == "unknown"
               for ln in early), early  # fmt: skip


async def test_through_the_emulated_stock_radio_the_loop_shown_is_the_flights_own(
    make_config, monkeypatch, capsys,
):
    cfg = _radio_config(make_config)
    daemon = Daemon(cfg)
    rec = _instrument(daemon, monkeypatch)
    summary, steer_s = await _fly(daemon, 40.0)
    figures = _judge(rec, summary, _truth(daemon, rec), steer_s, (FITS_SHARE, FITS_SHARE))
    with capsys.disabled():  # the figures, for docs/latency.md (shown with -s)
        print(figures)
    _unknown_until_answered(rec)
    loop = summary["loop_latency"]
    assert loop["radio_settings"] == "sim.radio (the emulated pair's settings)", loop
    assert loop["uplink_standing_queue"]["bytes"] == 0.0  # it fits: no correction
    # nor of the probes, but for a loaded machine's bursts: turn-taking never holds more
    # than a window's worth, a stalled loop's batch of writes may (then that probe did
    # wait: 1 of 51 and 3 of 55 beside a second suite and two burners). A size rule firing
    # on the turn-taking itself would take most of them.
    queued = re.search(r"standing queue ahead of (\d+) of them",
                       loop["hand_to_vehicle"]["link_basis"])  # fmt: skip
    assert (int(queued.group(1)) if queued else 0) <= max(2, 0.25 * loop["timesync_probes"]), loop
    model = loop["model"]  # the TDM model beside, for the same settings
    assert model["hand_to_vehicle_link_ms"]["p50"] > 0
    lines = [ln for _, _, ln in rec.shown if isinstance(ln["hand_vehicle_ms"], float)]
    assert lines and all(isinstance(ln["hand_vehicle_model_ms"], float) for ln in lines)
    # the operator view shows the status line's own figures, its loop a field of its own
    assert rec.views[-1]["loop"]["hand_vehicle_ms"] == rec.shown[-1][2]["hand_vehicle_ms"]
    # the closing 'flight summary' line carries them
    capsys.readouterr()
    _print_summary(summary, json_logs=False)
    err = capsys.readouterr().err
    assert f"hand_to_vehicle_ms={summary['hand_to_vehicle_ms']}" in err, err


async def test_an_uplink_that_does_not_fit_gives_the_queue_to_the_up_leg(make_config, monkeypatch):
    """Setpoints and gimbal commands at 30 Hz (3 kB/s) through a radio at 32 kbit/s (about
    1.4 kB/s): the ground radio's buffer stands full, the up leg waits a second and more,
    the down leg (telemetry at 5 Hz, which fits) does not. An even split of the round
    trip would put half the queue on the platform's side."""
    cfg = _radio_config(make_config, vehicle={"telemetry_hz": 5},
                        # its heartbeats lost in the full buffer, the vehicle's own GCS
                        # failsafe would take it out of GUIDED: not what is tried here
                        sim={"radio": {"air_rate_kbps": 32}, "params": {"FS_GCS_ENABLE": 0}},
                        feedback={"gimbal": {"enabled": True}})  # fmt: skip
    daemon = Daemon(cfg)
    rec = _instrument(daemon, monkeypatch)
    summary, steer_s = await _fly(daemon, 40.0)
    _up, down = truth = _truth(daemon, rec)
    print(_judge(rec, summary, truth, steer_s, (FITS_SHARE, OVERLOAD_DOWN_SHARE)))
    queue = summary["loop_latency"]["uplink_standing_queue"]
    assert queue["bytes"] > 500 and queue["ms"] > 200, queue
    # what the even split would have shown is far off: the queue is what the split needs
    even_ms = summary["rtt_ms"]["median"] / 2
    true_down_ms = statistics.median(v for t, v in down if t >= steer_s) * 1e3
    assert even_ms > 2 * true_down_ms, (even_ms, true_down_ms)


async def test_a_vehicle_that_never_answers_timesync_shows_unknown_throughout(
    make_config, monkeypatch, capsys,
):
    """No radio, and no TIMESYNC answer (a vehicle or router that drops them): the
    round trip, the clock offset and so both legs are unknown; flyer says so, in every
    status line, the summary, its closing line and the operator view, and never a
    number; without radio settings, no model figure either."""
    monkeypatch.setattr(SimVehicle, "_on_timesync", lambda self, msg, t: None)
    cfg = make_config(vehicle={"link": "sim"}, latency={"timesync_hz": 4})
    daemon = Daemon(cfg)
    rec = _instrument(daemon, monkeypatch)
    summary, _ = await _fly(daemon, 6.0)
    assert daemon.sim.received["TIMESYNC"] >= 10  # probes went out, none came back
    assert summary["latency"]["timesync"]["answered"] == 0
    assert len(rec.stamped) > 100 and len(daemon.feedback.made_s) > 100  # type: ignore[attr-defined]
    assert rec.shown
    for _, _, line in rec.shown:
        assert line["hand_vehicle_ms"] == "unknown" and line["vehicle_platform_ms"] == "unknown"
        assert "hand_vehicle_model_ms" not in line
    assert all(v["loop"] == {"hand_vehicle_ms": "unknown", "vehicle_platform_ms": "unknown"}
               for v in rec.views)  # fmt: skip
    assert summary["hand_to_vehicle_ms"] == summary["vehicle_to_platform_ms"] == "unknown"
    loop = summary["loop_latency"]
    assert loop["hand_to_vehicle"]["unknown_because"] == "no TIMESYNC answer yet"
    assert loop["vehicle_to_platform"]["link_ms"] == "unknown"
    assert loop["model"] is None and loop["radio_settings"] is None
    assert loop["uplink_standing_queue"] is None  # no SiK radio in the path
    # flyer's own share is measured all the same: only the link is unknown
    assert isinstance(loop["hand_to_vehicle"]["flyer_ms"], float)
    capsys.readouterr()
    _print_summary(summary, json_logs=False)
    err = capsys.readouterr().err
    assert "hand_to_vehicle_ms=unknown" in err and "vehicle_to_platform_ms=unknown" in err
    assert not any(isinstance(line["hand_vehicle_ms"], float) for _, _, line in rec.shown)
    assert math.isnan(daemon.session.latency.rtt.median)
