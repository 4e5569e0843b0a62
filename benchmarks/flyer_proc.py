"""flyer's daemon, instrumented, in its own process: the tick's timing and work, its CPU.

Run by benchmarks.rig. After the vehicle is steered (phase STEER) it measures
`--windows` windows of `--window-s` seconds, then stops the daemon and prints one JSON
line. The instruments are benchmark-only and cheap (one clock read and a list append):
- the daemon's own `tick_lateness` stats object (seconds after each deadline) is swapped
  for one that also keeps every sample, and marks the start of the next tick's work;
- the paddles' latest-value holder marks when the tick read a fresh sample;
- the bytes-out hook marks when a setpoint's bytes (SET_POSITION_TARGET_LOCAL_NED, id 84)
  were written: own work = tick read the sample -> bytes written;
- `sleep_until` marks the end of the tick's work.
CPU is this process's `time.process_time()` (every thread) over each window.
"""

from __future__ import annotations

import argparse
import asyncio
import json
import math
import os
import sys
import time
from typing import Any

import flyer.daemon as daemon_mod
from flyer.config import load_config
from flyer.daemon import Daemon, Phase, freeze_startup_objects
from flyer.latency.stats import RollingStats
from flyer.latest import Latest

SETPOINT_MSGID = 84  # SET_POSITION_TARGET_LOCAL_NED
SUMMARY_KEYS = ("commands_sent", "ticks", "tick_overruns", "command_age_ms", "tick_lateness_ms",
                "link", "devices")  # fmt: skip


def _msgid(data: bytes) -> int:
    if len(data) >= 10 and data[0] == 0xFD:
        return data[7] | data[8] << 8 | data[9] << 16
    if len(data) >= 6 and data[0] == 0xFE:
        return data[5]
    return -1


class Probe:
    """Every stamp of the measured windows (monotonic seconds)."""

    def __init__(self) -> None:
        self.on = False
        self.tick_start_s = math.nan
        self.read_s = math.nan  # the tick took a fresh paddle sample
        self.sample_t_s = math.nan  # that sample's arrival
        self.lateness_s: list[float] = []
        self.deadline_s: list[float] = []  # each measured tick's deadline (with lateness_s)
        self.view_busy: list[tuple[float, float]] = []  # (start, end) of each view push
        self.work_s: list[float] = []  # tick start -> setpoint bytes written
        self.own_s: list[float] = []  # sample read by the tick -> setpoint bytes written
        self.age_s: list[float] = []  # sample arrival -> setpoint bytes written
        self.tick_total_s: list[float] = []  # tick start -> its work done (sleep starts)
        self.setpoints_t_s: list[float] = []


class _Lateness(RollingStats):
    __slots__ = ("probe",)

    def __init__(self, probe: Probe) -> None:
        super().__init__(100_000)
        self.probe = probe

    def add(self, value: float) -> bool:
        p = self.probe
        if p.on:
            p.lateness_s.append(value)
            p.deadline_s.append(time.monotonic() - value)
        p.tick_start_s = time.monotonic()  # the next tick's work starts now
        p.read_s = math.nan
        return super().add(value)


class _StampedLatest(Latest[Any]):
    __slots__ = ("probe",)

    def __init__(self, probe: Probe) -> None:
        super().__init__()
        self.probe = probe

    def fresh(self, now_s: float, max_age_s: float) -> Any:
        value = super().fresh(now_s, max_age_s)
        if value is not None:
            self.probe.read_s = time.monotonic()
            self.probe.sample_t_s = self.t_s
        return value


class BenchDaemon(Daemon):
    probe: Probe

    def _on_bytes_out(self, data: bytes, t_s: float) -> None:
        super()._on_bytes_out(data, t_s)
        p = self.probe
        if p.on and _msgid(data) == SETPOINT_MSGID:
            p.setpoints_t_s.append(t_s)
            if math.isfinite(p.tick_start_s):
                p.work_s.append(t_s - p.tick_start_s)
            if math.isfinite(p.read_s):
                p.own_s.append(t_s - p.read_s)
                p.age_s.append(t_s - p.sample_t_s)
                p.read_s = math.nan


def _instrument(d: BenchDaemon) -> Probe:
    p = d.probe = Probe()
    d.tick_lateness = _Lateness(p)
    d.paddles = _StampedLatest(p)
    real_sleep_until = daemon_mod.sleep_until

    async def sleep_until(deadline_s: float) -> None:
        if p.on and math.isfinite(p.tick_start_s):
            p.tick_total_s.append(time.monotonic() - p.tick_start_s)
        await real_sleep_until(deadline_s)

    daemon_mod.sleep_until = sleep_until  # the tick looks it up in the module each time
    return p


def _window(p: Probe, marks: dict[str, int], t0: float, t1: float, c0: float, c1: float,
            overruns: int) -> dict[str, Any]:  # fmt: skip
    def cut(name: str) -> list[float]:
        values: list[float] = getattr(p, name)
        out = values[marks.get(name, 0):]
        marks[name] = len(values)
        return out

    return {"wall_s": t1 - t0, "cpu_s": c1 - c0, "overruns": overruns,
            "lateness_s": cut("lateness_s"), "work_s": cut("work_s"), "own_s": cut("own_s"),
            "age_s": cut("age_s"), "tick_total_s": cut("tick_total_s")}  # fmt: skip


async def _measure(args: argparse.Namespace) -> dict[str, Any]:
    cfg = load_config(args.config)
    freeze_startup_objects()  # as flyer run does
    d = BenchDaemon(cfg)
    p = _instrument(d)
    if args.view_clients >= 0:  # the browser view on, with this many pages (benchmarks.view)
        from flyer.view.live import attach_live_view

        view = attach_live_view(d, "127.0.0.1", 0)
        real_push = view.push_once

        def push_once(now_s: float) -> None:  # when the view held the loop
            real_push(now_s)
            if p.on:
                p.view_busy.append((now_s, time.monotonic()))

        view.push_once = push_once  # type: ignore[method-assign]
    stop = asyncio.Event()
    run = asyncio.create_task(d.run(stop))
    started_s = time.monotonic()
    want = (Phase.STEER,) if args.wait_steer else (Phase.STEER, Phase.CLIMB, Phase.HOLD)
    while d.phase not in want:
        if run.done() or time.monotonic() - started_s > args.start_timeout_s:
            stop.set()
            summary = await run
            return {"error": f"never reached {want[0]} (phase {d.phase})", "summary": summary}
        await asyncio.sleep(0.05)
    await asyncio.sleep(0.5)  # past the first steering ticks
    clients = await _start_view_clients(d, args) if args.view_clients > 0 else None
    windows = []
    prof = None
    if args.profile:
        import cProfile

        prof = cProfile.Profile()
        prof.enable()
    p.on = True
    t0, c0, o0 = time.monotonic(), time.process_time(), d.tick_overruns
    marks: dict[str, int] = {}
    for _ in range(args.windows):
        await asyncio.sleep(args.window_s)
        t1, c1, o1 = time.monotonic(), time.process_time(), d.tick_overruns
        windows.append(_window(p, marks, t0, t1, c0, c1, o1 - o0))
        t0, c0, o0 = t1, c1, o1
    p.on = False
    if prof is not None:
        prof.disable()
        prof.dump_stats(args.profile)
    view_clients = None
    if clients is not None:  # not on the loop: a browser takes a second to close
        view_clients = await asyncio.get_running_loop().run_in_executor(
            None, _stop_view_clients, clients)
    view = d.view.stats() if d.view is not None else None
    stop.set()
    summary = await run
    return {
        "view": view, "view_clients": view_clients,
        "view_overlap": _view_overlap(p),
        "rate_hz": cfg.vehicle.rate_hz,
        "start_to_measure_s": round(time.monotonic() - started_s, 3),
        "windows": windows,
        "setpoints_t_s": p.setpoints_t_s,
        "phase_at_end": str(d.phase),
        "summary": {k: summary.get(k) for k in SUMMARY_KEYS},
    }


def _view_overlap(p: Probe) -> dict[str, Any] | None:
    """Ticks that a view push could have delayed: the push held the loop at the tick's
    deadline or between it and when the tick ran."""
    if not p.view_busy:
        return None
    busy = sorted(p.view_busy)
    starts = [b[0] for b in busy]
    import bisect

    late = hit = 0
    for deadline, lateness in zip(p.deadline_s, p.lateness_s, strict=False):
        if lateness > 0.5e-3:
            late += 1
        i = bisect.bisect_right(starts, deadline + max(lateness, 0.0)) - 1
        if i >= 0 and busy[i][1] > deadline:  # the newest push before the tick ran ended late
            hit += 1
    work = [b - a for a, b in busy]
    return {"ticks": len(p.lateness_s), "late_over_0_5ms": late, "delayed_by_push": hit,
            "pushes": len(busy), "push_work_max_ms": round(max(work) * 1e3, 3)}


async def _start_view_clients(d: BenchDaemon, args: argparse.Namespace) -> Any:
    import subprocess

    proc = subprocess.Popen(
        [sys.executable, "-m", "benchmarks.view_clients", "--port", str(d.view.bound_port),
         "--n", str(args.view_clients), "--kind", args.view_kind,
         "--nice", str(args.view_nice)],
        stdin=subprocess.PIPE, stdout=subprocess.PIPE, stderr=subprocess.DEVNULL, text=True,
    )  # fmt: skip
    loop = asyncio.get_running_loop()
    line = await loop.run_in_executor(None, proc.stdout.readline)  # type: ignore[union-attr]
    if not line:
        raise RuntimeError(f"view clients ({args.view_kind}) did not start")
    await asyncio.sleep(1.0)  # past the pages' own start (a browser's first frames)
    return proc


def _stop_view_clients(proc: Any) -> Any:
    proc.stdin.close()
    line = proc.stdout.readline()
    proc.wait(timeout=20)
    return json.loads(line) if line else None


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("config")
    ap.add_argument("--windows", type=int, default=3)
    ap.add_argument("--window-s", type=float, default=5.0)
    ap.add_argument("--start-timeout-s", type=float, default=30.0)
    ap.add_argument("--profile", default=None, help="cProfile the measured windows to FILE")
    ap.add_argument("--no-wait-steer", dest="wait_steer", action="store_false")
    ap.add_argument("--view-clients", type=int, default=-1,
                    help="serve the view (0: with no page) and open this many pages")
    ap.add_argument("--view-kind", choices=("ws", "chromium"), default="ws")
    ap.add_argument("--view-nice", type=int, default=0)
    args = ap.parse_args()
    from flyer import logs

    logs.configure(os.environ.get("BENCH_LOG", "warning"), False)
    out = asyncio.run(_measure(args))
    print(json.dumps(out, default=str), flush=True)


if __name__ == "__main__":
    sys.exit(main())
