"""Loopback round trip of one MAVLink exchange: a setpoint out, the echo back, matched.

Three paths to the same far end (benchmarks.echo_proc, a raw UDP echo in its own process):
- floor: a blocking raw socket sends the already-packed bytes and waits for them back;
- flyer: flyer's link as `flyer run` drives it (uvloop, MavlinkEndpoint's fast path):
  pack + write the setpoint, then receive + frame + match on the echoed
  SET_POSITION_TARGET_LOCAL_NED's time_boot_ms;
- flyer_baseline: the same on asyncio's standard loop with the link as it was
  (pymavlink's encode, pack and parse, asyncio's datagram transport);
- mavproxy: the same flyer client, with MAVProxy as a router in the middle
  (`--master udpout:echo --out udpin:client`: flyer -> MAVProxy -> echo -> MAVProxy -> flyer).
Each back to back and paced at 30 Hz (the CPU idles between exchanges, as at 30 Hz).
"""

from __future__ import annotations

import asyncio
import contextlib
import shutil
import subprocess
import sys
import tempfile
import time
from pathlib import Path
from typing import Any

from pymavlink.dialects.v20 import ardupilotmega as mav

from benchmarks.rig import ROOT, free_udp_port
from benchmarks.stats import pct, runs
from flyer.link import runtime
from flyer.link.mavlink import MavlinkEndpoint
from flyer.link.url import parse_link_url

WARMUP = 10  # exchanges dropped from the front of each series
TIMEOUT_S = 0.5
SOURCE_SYSTEM = 254  # not MAVProxy's own 255


def _encode(codec: mav.MAVLink, k: int) -> mav.MAVLink_message:
    """The daemon's setpoint (session.send_velocity's fields); k in time_boot_ms to match."""
    return codec.set_position_target_local_ned_encode(
        k, 1, 1, 8, 1479, 0.0, 0.0, 0.0, 8.44, 8.46, -1.05, 0.0, 0.0, 0.0, 0.0, 0.472
    )


def floor_rtts(port: int, n: int, pace_hz: float | None) -> tuple[list[float], int]:
    import socket

    codec = mav.MAVLink(None, srcSystem=SOURCE_SYSTEM, srcComponent=190)
    frames = [_encode(codec, k).pack(codec) for k in range(n + WARMUP)]
    out: list[float] = []
    lost = 0
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as sock:
        sock.connect(("127.0.0.1", port))
        sock.settimeout(TIMEOUT_S)
        deadline = time.monotonic()
        for k, data in enumerate(frames):
            if pace_hz:
                deadline += 1.0 / pace_hz
                time.sleep(max(0.0, deadline - time.monotonic()))
            t0 = time.perf_counter()
            sock.send(data)
            try:
                while sock.recv(4096) != data:
                    pass
            except TimeoutError:
                lost += 1
                continue
            if k >= WARMUP:
                out.append(time.perf_counter() - t0)
    return out, lost


class _BaselineEndpoint(MavlinkEndpoint):
    FAST_CODEC = False


async def _flyer_rtts(port: int, n: int, pace_hz: float | None,
                      baseline: bool = False) -> tuple[list[float], int]:  # fmt: skip
    loop = asyncio.get_running_loop()
    waiting: dict[int, tuple[float, asyncio.Future[float]]] = {}

    def on_message(msg: mav.MAVLink_message, _t_rx_s: float) -> None:
        if msg.get_msgId() == mav.MAVLINK_MSG_ID_SET_POSITION_TARGET_LOCAL_NED:
            entry = waiting.pop(msg.time_boot_ms, None)
            if entry is not None and not entry[1].done():
                entry[1].set_result(time.perf_counter() - entry[0])

    cls = _BaselineEndpoint if baseline else MavlinkEndpoint
    ep = cls(parse_link_url(f"udpout:127.0.0.1:{port}"), source_system=SOURCE_SYSTEM,
             source_component=190, on_message=on_message, name="bench")  # fmt: skip
    await ep.open()
    out: list[float] = []
    lost = 0
    try:
        deadline = time.monotonic()
        for k in range(n + WARMUP):
            if pace_hz:
                deadline += 1.0 / pace_hz
                await asyncio.sleep(max(0.0, deadline - time.monotonic()))
            fut: asyncio.Future[float] = loop.create_future()
            t0 = time.perf_counter()
            waiting[k] = (t0, fut)
            # session.send_velocity's call (the fields of _encode)
            ep.send_velocity_setpoint(k, 1, 1, 8, 1479, 8.44, 8.46, -1.05, 0.472)
            try:
                rtt = await asyncio.wait_for(fut, TIMEOUT_S)
            except TimeoutError:
                lost += 1
                waiting.pop(k, None)
                continue
            if k >= WARMUP:
                out.append(rtt)
    finally:
        await ep.close()
    return out, lost


def flyer_rtts(port: int, n: int, pace_hz: float | None,
               baseline: bool = False) -> tuple[list[float], int]:  # fmt: skip
    loop = "asyncio" if baseline else None  # None: uvloop, as flyer run
    return runtime.run(lambda: _flyer_rtts(port, n, pace_hz, baseline), loop)


async def _probe(port: int, timeout_s: float) -> bool:
    """Whether an exchange gets through (MAVProxy is up and routing)."""
    end_s = time.monotonic() + timeout_s
    while time.monotonic() < end_s:
        got, _lost = await _flyer_rtts(port, 1, None)
        if got:
            return True
        await asyncio.sleep(0.2)
    return False


class _Echo:
    def __init__(self) -> None:
        self.proc = subprocess.Popen([sys.executable, "-m", "benchmarks.echo_proc"], cwd=ROOT,
                                     stdout=subprocess.PIPE, text=True)  # fmt: skip
        assert self.proc.stdout is not None
        self.port = int(self.proc.stdout.readline())

    def close(self) -> None:
        self.proc.terminate()
        self.proc.wait(timeout=5)
        if self.proc.stdout is not None:
            self.proc.stdout.close()


def mavproxy_command() -> list[str] | None:
    exe = Path(sys.executable).parent / "mavproxy.py"
    if exe.exists():
        return [sys.executable, str(exe)]
    found = shutil.which("mavproxy.py")
    return [found] if found else None


def mavproxy_version() -> str | None:
    with contextlib.suppress(Exception):
        from importlib.metadata import version

        return version("MAVProxy")
    return None


class _MavProxy:
    """MAVProxy as a router: its master is the echo, its output the flyer client."""

    def __init__(self, echo_port: int, start_timeout_s: float) -> None:
        self.available = False
        self.reason = ""
        self.port = free_udp_port()
        self.proc: subprocess.Popen[bytes] | None = None
        self._tmp = tempfile.TemporaryDirectory(prefix="flyer-bench-mavproxy-")
        cmd = mavproxy_command()
        if cmd is None:
            self.reason = "mavproxy.py not installed (make bench installs it into the venv)"
            return
        args = [*cmd, f"--master=udpout:127.0.0.1:{echo_port}",
                f"--out=udpin:127.0.0.1:{self.port}", "--daemon", "--non-interactive",
                "--nowait", f"--state-basedir={self._tmp.name}"]  # fmt: skip
        try:
            self.proc = subprocess.Popen(args, cwd=self._tmp.name, stdin=subprocess.DEVNULL,
                                         stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
        except OSError as exc:
            self.reason = f"could not start mavproxy.py: {exc}"
            return
        if asyncio.run(_probe(self.port, start_timeout_s)):
            self.available = True
        else:
            code = self.proc.poll()
            self.reason = (f"mavproxy.py exited with {code}" if code is not None
                           else f"no exchange through MAVProxy within {start_timeout_s:g} s")

    def close(self) -> None:
        if self.proc is not None and self.proc.poll() is None:
            self.proc.terminate()
            try:
                self.proc.wait(timeout=5)
            except subprocess.TimeoutExpired:
                self.proc.kill()
                self.proc.wait()
        self._tmp.cleanup()


def _series(values: list[float]) -> dict[str, float]:
    return {"median_us": pct(values, 50) * 1e6, "p99_us": pct(values, 99) * 1e6}


def measure(rounds: int, n_b2b: int, n_paced: int, *, use_mavproxy: bool = True,
            mavproxy_start_s: float = 20.0) -> dict[str, Any]:  # fmt: skip
    """Median and p99 per path and pacing, per round; ratios taken within each round."""
    echo = _Echo()
    proxy = _MavProxy(echo.port, mavproxy_start_s) if use_mavproxy else None
    try:
        per_round: list[dict[str, Any]] = []
        lost = {"floor": 0, "flyer": 0, "flyer_baseline": 0, "mavproxy": 0}
        for _ in range(rounds):
            r: dict[str, Any] = {}
            for pacing, n, hz in (("b2b", n_b2b, None), ("30hz", n_paced, 30.0)):
                got, lf = floor_rtts(echo.port, n, hz)
                r[f"floor_{pacing}"], lost["floor"] = _series(got), lost["floor"] + lf
                got, lf = flyer_rtts(echo.port, n, hz)
                r[f"flyer_{pacing}"], lost["flyer"] = _series(got), lost["flyer"] + lf
                got, lf = flyer_rtts(echo.port, n, hz, baseline=True)
                r[f"flyer_baseline_{pacing}"] = _series(got)
                lost["flyer_baseline"] += lf
                if proxy is not None and proxy.available:
                    got, lf = flyer_rtts(proxy.port, n, hz)
                    r[f"mavproxy_{pacing}"] = _series(got)
                    lost["mavproxy"] += lf
            per_round.append(r)
    finally:
        if proxy is not None:
            proxy.close()
        echo.close()

    figures: dict[str, Any] = {}
    for pacing in ("b2b", "30hz"):
        for path in ("floor", "flyer", "flyer_baseline", "mavproxy"):
            for stat in ("median_us", "p99_us"):
                key = f"{path}_{pacing}"
                figures[f"rtt_{path}_{pacing}_{stat}"] = runs(
                    [r[key][stat] for r in per_round if key in r], 1
                )
        for stat in ("median", "p99"):
            s = f"{stat}_us"
            figures[f"ratio_flyer_over_floor_{pacing}_{stat}"] = runs(
                [r[f"flyer_{pacing}"][s] / r[f"floor_{pacing}"][s] for r in per_round], 2
            )
            figures[f"ratio_flyer_baseline_over_floor_{pacing}_{stat}"] = runs(
                [r[f"flyer_baseline_{pacing}"][s] / r[f"floor_{pacing}"][s] for r in per_round], 2
            )
            figures[f"ratio_mavproxy_over_flyer_{pacing}_{stat}"] = runs(
                [r[f"mavproxy_{pacing}"][s] / r[f"flyer_{pacing}"][s]
                 for r in per_round if f"mavproxy_{pacing}" in r], 2,
            )
    return {
        "figures": figures,
        "mavproxy": {
            "available": bool(proxy and proxy.available),
            "version": mavproxy_version(),
            "reason": None if proxy and proxy.available else (proxy.reason if proxy else "skipped"),
        },
        "lost": lost,
        "exchanges": {"rounds": rounds, "back_to_back": n_b2b, "paced_30hz": n_paced},
    }
