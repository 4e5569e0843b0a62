"""Soak: `flyer run` for N minutes, its memory, CPU, open files and tlog sampled.

    python -m benchmarks --only soak [--soak-minutes N]   # default 20 minutes

Two setups, run side by side (each uses a few % of a core):
- `embedded`: `flyer run --config configs/sim-devices.yaml`: the simulated vehicle and the
  fake devices in flyer's process, as a demo rig runs all day;
- `udp`: the same config with `vehicle.link` on loopback UDP to `flyer sim-vehicle` in
  another process: flyer's process as it is with a real vehicle (sampled too).

Every `interval_s` (15 s by default) each process's RSS (/proc/PID/status VmRSS), CPU
(/proc/PID/stat utime + stime), open files (/proc/PID/fd) and the flight's tlog size are
read. Figures, per setup: the RSS slope in KB/min after the first minute (a least-squares
line: a window that is still filling shows as a slope, a leak as one that stays), the
same over the last half alone, the CPU used (the slope of the CPU seconds, % of one core)
and its trend (% points a minute), the open files first and last, the tlog's bytes a
minute. The target (issue 24): RSS slope under 10 KB/min after the first minute.
"""

from __future__ import annotations

import contextlib
import itertools
import math
import os
import subprocess
import sys
import tempfile
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import yaml

ROOT = Path(__file__).resolve().parent.parent
DEVICES_CONFIG = ROOT / "configs" / "sim-devices.yaml"
RSS_SLOPE_LIMIT_KB_PER_MIN = 10.0
WARMUP_S = 60.0  # the fits start after the first minute (takeoff, windows filling)
STOP_GRACE_S = 60.0  # --duration's own stop: it lands the session, restores, closes
CLOCK_TICKS_HZ = os.sysconf("SC_CLK_TCK")


def slope(xs: Sequence[float], ys: Sequence[float]) -> float | None:
    """The least-squares slope of ys over xs; None with fewer than 3 points."""
    n = len(xs)
    if n < 3 or n != len(ys):
        return None
    mx, my = sum(xs) / n, sum(ys) / n
    sxx = sum((x - mx) ** 2 for x in xs)
    if sxx == 0:
        return None
    return sum((x - mx) * (y - my) for x, y in zip(xs, ys, strict=True)) / sxx


@dataclass(frozen=True, slots=True)
class Sample:
    t_s: float  # since the process started (monotonic)
    rss_kb: int
    cpu_s: float  # utime + stime
    open_files: int
    tlog_bytes: int


def read_proc(pid: int) -> tuple[int, float, int] | None:
    """(VmRSS in KB, utime + stime in s, open file descriptors) of `pid`; None if gone."""
    try:
        status = Path(f"/proc/{pid}/status").read_text()
        stat = Path(f"/proc/{pid}/stat").read_text()
        fds = len(os.listdir(f"/proc/{pid}/fd"))
    except (FileNotFoundError, ProcessLookupError, PermissionError):
        return None
    rss_kb = next((int(line.split()[1]) for line in status.splitlines()
                   if line.startswith("VmRSS:")), 0)  # fmt: skip
    fields = stat[stat.rindex(")") + 2 :].split()  # after the command's name, field 3 on
    cpu_s = (int(fields[11]) + int(fields[12])) / CLOCK_TICKS_HZ  # utime, stime: 14, 15
    return rss_kb, cpu_s, fds


def tlog_bytes(root: Path) -> int:
    return sum(p.stat().st_size for p in root.glob("*/*.tlog") if p.is_file())


@dataclass
class Watched:
    """One process sampled: its samples and its end."""

    name: str
    proc: subprocess.Popen[bytes]
    t0_s: float
    records_root: Path | None
    log_path: Path
    samples: list[Sample] = field(default_factory=list)

    def sample(self, now_s: float) -> None:
        got = read_proc(self.proc.pid)
        if got is None or self.proc.poll() is not None:
            return
        rss_kb, cpu_s, fds = got
        tlog = tlog_bytes(self.records_root) if self.records_root is not None else 0
        self.samples.append(Sample(now_s - self.t0_s, rss_kb, cpu_s, fds, tlog))


def figures_of(samples: Sequence[Sample], warmup_s: float = WARMUP_S) -> dict[str, Any]:
    """The soak's figures of one process from its samples."""
    after = [s for s in samples if s.t_s >= warmup_s]
    half = [s for s in after if s.t_s >= (after[0].t_s + after[-1].t_s) / 2] if after else []

    def per_min(pts: Sequence[Sample], value: Callable[[Sample], float]) -> float | None:
        k = slope([s.t_s / 60.0 for s in pts], [value(s) for s in pts])
        return None if k is None else round(k, 2)

    cpu = slope([s.t_s for s in after], [s.cpu_s for s in after])
    # each interval's CPU %, and how it moves minute by minute (a tick doing ever more)
    pct = [(b.t_s / 60.0, 100.0 * (b.cpu_s - a.cpu_s) / (b.t_s - a.t_s))
           for a, b in itertools.pairwise(after) if b.t_s > a.t_s]  # fmt: skip
    trend = slope([m for m, _ in pct], [p for _, p in pct])
    return {
        "samples": len(samples),
        "span_s": round(samples[-1].t_s - samples[0].t_s, 1) if samples else 0.0,
        "rss_kb_first": samples[0].rss_kb if samples else None,
        "rss_kb_at_warmup": after[0].rss_kb if after else None,
        "rss_kb_last": samples[-1].rss_kb if samples else None,
        "rss_kb_max": max(s.rss_kb for s in samples) if samples else None,
        "rss_slope_kb_per_min": per_min(after, lambda s: s.rss_kb),
        "rss_slope_last_half_kb_per_min": per_min(half, lambda s: s.rss_kb),
        "cpu_pct": None if cpu is None else round(100.0 * cpu, 2),
        "cpu_pct_trend_per_min": None if trend is None else round(trend, 3),
        "open_files_first": samples[0].open_files if samples else None,
        "open_files_last": samples[-1].open_files if samples else None,
        "open_files_max": max(s.open_files for s in samples) if samples else None,
        "tlog_bytes_per_min": per_min(after, lambda s: s.tlog_bytes),
        "tlog_bytes_last": samples[-1].tlog_bytes if samples else None,
    }


def _config(path: Path, records_root: Path, link: str | None) -> Path:
    data = yaml.safe_load(DEVICES_CONFIG.read_text())
    if link is not None:
        data["vehicle"]["link"] = link
    data["records"] = {"enabled": True, "root": str(records_root)}
    path.write_text(yaml.safe_dump(data))
    return path


def _start(name: str, argv: list[str], work: Path, records_root: Path | None) -> Watched:
    log_path = work / f"{name}.log"
    with log_path.open("wb") as log:  # the child keeps its own descriptor
        proc = subprocess.Popen([sys.executable, "-m", "flyer", *argv], cwd=ROOT,
                                stdin=subprocess.DEVNULL, stdout=log, stderr=subprocess.STDOUT)
    return Watched(name, proc, time.monotonic(), records_root, log_path)


def _free_udp_port() -> int:
    import socket

    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as s:
        s.bind(("127.0.0.1", 0))
        return int(s.getsockname()[1])


def measure(minutes: float, log: Callable[[str], None], interval_s: float = 15.0,
            setups: Sequence[str] = ("embedded", "udp")) -> dict[str, Any]:  # fmt: skip
    """Run the setups side by side for `minutes`, sampling; their figures and samples."""
    duration_s = minutes * 60.0
    work = Path(tempfile.mkdtemp(prefix="flyer-soak-"))
    watched: list[Watched] = []
    flyers: dict[str, Watched] = {}
    try:
        if "embedded" in setups:
            root = work / "flights-embedded"
            cfg = _config(work / "embedded.yaml", root, None)
            w = _start("embedded", ["run", "--config", str(cfg), "--duration", f"{duration_s:g}"],
                       work, root)  # fmt: skip
            watched.append(w)
            flyers["embedded"] = w
        if "udp" in setups:
            port = _free_udp_port()
            vehicle = _start("udp_sim_vehicle", [
                "sim-vehicle", "--link", f"udpin:127.0.0.1:{port}", "--config",
                str(DEVICES_CONFIG), "--duration", f"{duration_s + STOP_GRACE_S:g}"], work, None)
            watched.append(vehicle)
            time.sleep(2.0)  # bound before flyer sends (it retries anyway)
            root = work / "flights-udp"
            cfg = _config(work / "udp.yaml", root, f"udpout:127.0.0.1:{port}")
            w = _start("udp", ["run", "--config", str(cfg), "--duration", f"{duration_s:g}"],
                       work, root)
            watched.append(w)
            flyers["udp"] = w
        log(f"soak: {', '.join(flyers)} for {minutes:g} min, sampled every {interval_s:g} s "
            f"(logs in {work})")
        t_end = time.monotonic() + duration_s
        next_s = time.monotonic()
        next_word = time.monotonic() + 300.0
        while any(w.proc.poll() is None for w in flyers.values()):
            now = time.monotonic()
            if now >= next_s:
                for w in watched:
                    w.sample(now)
                next_s += interval_s
            if now >= next_word:
                left = max(0.0, (t_end - now) / 60.0)
                rss = ", ".join(f"{w.name} {w.samples[-1].rss_kb} KB" for w in watched
                                if w.samples)  # fmt: skip
                log(f"soak: {left:.1f} min left; RSS {rss}")
                next_word += 300.0
            if now > t_end + STOP_GRACE_S:
                log("soak: flyer did not stop on its --duration: terminated")
                break
            time.sleep(min(1.0, max(0.0, next_s - time.monotonic())))
    finally:
        for w in watched:
            if w.proc.poll() is None:
                w.proc.terminate()
                with contextlib.suppress(subprocess.TimeoutExpired):
                    w.proc.wait(timeout=10)
            if w.proc.poll() is None:
                w.proc.kill()
                w.proc.wait()
    details: dict[str, Any] = {"minutes": minutes, "interval_s": interval_s,
                               "warmup_s": WARMUP_S, "work_dir": str(work), "setups": {}}
    figures: dict[str, Any] = {}
    for w in watched:
        fig = figures_of(w.samples)
        fig["exit_status"] = w.proc.returncode
        fig["log_tail"] = _tail(w.log_path)
        details["setups"][w.name] = {
            "figures": fig,
            "samples": [[round(s.t_s, 1), s.rss_kb, round(s.cpu_s, 2), s.open_files,
                         s.tlog_bytes] for s in w.samples],
            "sample_columns": ["t_s", "rss_kb", "cpu_s", "open_files", "tlog_bytes"],
        }
        for key in ("rss_slope_kb_per_min", "rss_slope_last_half_kb_per_min", "cpu_pct",
                    "cpu_pct_trend_per_min", "open_files_first", "open_files_last",
                    "tlog_bytes_per_min"):  # fmt: skip
            if w.name.endswith("sim_vehicle") and key.startswith("tlog"):
                continue
            figures[f"soak_{w.name}_{key}"] = _one(fig[key])
    return {"figures": figures, "details": {"soak": details},
            "mavproxy": {"available": False, "version": None, "reason": "--only soak"}}


def _one(value: float | None) -> dict[str, Any]:
    ok = value is not None and math.isfinite(value)
    v = round(float(value), 3) if ok else None  # type: ignore[arg-type]
    return {"median": v, "min": v, "max": v, "runs": 1 if ok else 0}


def _tail(path: Path, lines: int = 6) -> list[str]:
    try:
        return path.read_text(errors="replace").splitlines()[-lines:]
    except OSError:
        return []
