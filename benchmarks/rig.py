"""The simulated rig in separate processes, so flyer's process holds only flyer.

    [flyer sim-vehicle] <-UDP loopback-> [flyer daemon, instrumented] <-ptys-> [fake devices]

`run_flyer(rate_hz, ...)` starts the three (the vehicle with `flyer sim-vehicle`, the
fake Birdly / head IMU / platform of configs/sim-devices.yaml in benchmarks.devices_proc,
the daemon in benchmarks.flyer_proc), waits for the daemon's JSON and stops the others.
"""

from __future__ import annotations

import contextlib
import json
import os
import socket
import subprocess
import sys
import tempfile
from collections.abc import Callable
from pathlib import Path
from typing import Any, TypeVar

import yaml

ROOT = Path(__file__).resolve().parent.parent
BASE_CONFIG = ROOT / "configs" / "sim-devices.yaml"


def free_udp_port() -> int:
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as s:
        s.bind(("127.0.0.1", 0))
        return int(s.getsockname()[1])


def bench_config_data(
    rate_hz: float, link: str, devices: dict[str, str] | None, records_root: str
) -> dict[str, Any]:
    """configs/sim-devices.yaml with the rate, the vehicle's address and the ptys' paths;
    the simulated vehicle arms and takes off fast (3 m, over a floor lowered to 2.5 m as
    the config's checks want; the pilot then climbs to its 25 m) so the measurement
    starts within seconds."""
    data = yaml.safe_load(BASE_CONFIG.read_text())
    data["vehicle"]["link"] = link
    data["vehicle"]["rate_hz"] = rate_hz
    data["vehicle"]["auto_takeoff"].update(altitude_m=3.0, climb_rate_mps=8.0)
    data.setdefault("safety", {})["floor_m"] = 2.5  # the takeoff altitude must be above it
    if devices is not None:
        data["inputs"]["paddles"]["serial"]["device"] = devices["paddles"]
        data["inputs"]["head"]["serial"]["device"] = devices["head"]
        data["feedback"]["platform"]["serial"]["device"] = devices["platform"]
    data["records"] = {"enabled": True, "root": records_root}
    data["logging"] = {"level": "warning"}
    data["sim"] = {"ekf_ready_s": 0.2, "takeoff_refuse_s": 0.2, "takeoff_speed_mps": 10.0}
    return data


def _python(module: str, *args: str) -> list[str]:
    return [sys.executable, "-m", module, *args]


def _read_json_line(proc: subprocess.Popen[str], what: str) -> dict[str, Any]:
    assert proc.stdout is not None
    line = proc.stdout.readline()
    if not line:
        err = proc.stderr.read() if proc.stderr else ""
        raise RuntimeError(f"{what} said nothing (exit {proc.poll()}): {err[-800:]}")
    return dict(json.loads(line))


def _stop(proc: subprocess.Popen[str]) -> None:
    if proc.poll() is None:
        proc.terminate()
        try:
            proc.wait(timeout=5)
        except subprocess.TimeoutExpired:
            proc.kill()
            proc.wait()


def run_flyer(
    rate_hz: float, windows: int, window_s: float, *, wait_steer: bool = True,
    start_timeout_s: float = 30.0, profile: str | None = None,
    extra_args: list[str] | None = None,
) -> dict[str, Any]:
    """One instrumented daemon run on the rig; its JSON (benchmarks.flyer_proc).
    `extra_args`: its switches, e.g. ["--loop", "asyncio", "--codec", "pymavlink"]."""
    procs: list[subprocess.Popen[str]] = []
    with tempfile.TemporaryDirectory(prefix="flyer-bench-") as tmp:
        try:
            port = free_udp_port()
            link_in, link_out = f"udpin:127.0.0.1:{port}", f"udpout:127.0.0.1:{port}"
            sim_cfg = Path(tmp) / "sim.yaml"
            sim_cfg.write_text(yaml.safe_dump(bench_config_data(rate_hz, link_in, None, tmp)))
            vehicle = subprocess.Popen(
                _python("flyer", "sim-vehicle", "--link", link_in, "--config", str(sim_cfg)),
                stdin=subprocess.DEVNULL, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL,
                text=True, cwd=ROOT,
            )
            procs.append(vehicle)
            devices = subprocess.Popen(
                _python("benchmarks.devices_proc", str(sim_cfg)),
                stdin=subprocess.PIPE, stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                text=True, cwd=ROOT,
            )
            procs.append(devices)
            paths = _read_json_line(devices, "fake devices")
            cfg = bench_config_data(rate_hz, link_out, paths, str(Path(tmp) / "flights"))
            flyer_cfg = Path(tmp) / "flyer.yaml"
            flyer_cfg.write_text(yaml.safe_dump(cfg))
            args = [str(flyer_cfg), "--windows", str(windows), "--window-s", str(window_s),
                    "--start-timeout-s", str(start_timeout_s),
                    "--out", str(Path(tmp) / "flyer.json")]  # fmt: skip
            if not wait_steer:
                args.append("--no-wait-steer")
            if profile:
                args += ["--profile", profile]
            args += extra_args or []
            flyer = subprocess.Popen(
                _python("benchmarks.flyer_proc", *args),
                stdin=subprocess.DEVNULL, stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                text=True, cwd=ROOT,
            )
            procs.append(flyer)
            out = _read_json_line(flyer, f"flyer at {rate_hz:g} Hz")
            if "out_file" in out:
                out = json.loads(Path(out["out_file"]).read_text())
            flyer.wait(timeout=10)
            if devices.stdin is not None:  # EOF: the fakes print their counters and exit
                devices.stdin.close()
            with contextlib.suppress(Exception):
                out["devices"] = _read_json_line(devices, "fake devices")
            return out
        finally:
            for proc in reversed(procs):
                _stop(proc)
                for f in (proc.stdout, proc.stderr):
                    if f is not None:
                        f.close()


T = TypeVar("T")
RUN_FAILED = (RuntimeError, OSError, ValueError, subprocess.SubprocessError)


def try_twice(run: Callable[[], T], label: str, failures: list[str],
              log: Callable[[str], None] | None = None) -> T | None:  # fmt: skip
    """`run()`, once more if it fails (a run that does not start: e.g. the simulated vehicle
    lost its port to another process on a shared machine); None after two failures, each
    in `failures`, so the round goes on without it."""
    for again in ("", " (again)"):
        try:
            return run()
        except RUN_FAILED as exc:
            failures.append(f"{label}{again}: {exc}")
            if log is not None and not again:
                log(f"  {label} failed ({exc}); once more")
    return None


def cpu_count() -> int:
    return os.cpu_count() or 1
