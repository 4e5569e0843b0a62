"""A serial link at another baud than the ground radio runs: docs/simulation.md's two lines
(`flyer sim-vehicle --sik-radio ...`, then `flyer run --config configs/sim-sik.yaml`, whose
link opens at 115200 while stock radios run 57600). flyer read the radios, logged "the
ground radio answered at 57600 baud, not 115200" as an info line, opened the port at 115200
anyway, heard nothing ("link lost, reconnecting" for a link never up) and exited 0 with
commands_sent=0. It refuses now, in one line naming both bauds and both fixes, exit 2,
before the link opens: a ground station known deaf arms and sends nothing.

Real processes on a pty: `flyer sim-vehicle` with the emulated pair, `flyer run` against it.
"""

import json
import os
import subprocess
import sys
from pathlib import Path

import pytest

import flyer

CODE_ROOT = Path(flyer.__file__).resolve().parents[1]  # the flyer under test
HANG_GUARD_S = 120.0  # only a guard against a process that never ends


def _env() -> dict[str, str]:
    return {**os.environ, "PYTHONUNBUFFERED": "1", "PYTHONPATH": str(CODE_ROOT)}


@pytest.fixture
def sik_vehicle(tmp_path):
    """`flyer sim-vehicle --sik-radio PATH` (stock radios, 57600 baud); PATH."""
    path = tmp_path / "sik"
    proc = subprocess.Popen(
        [sys.executable, "-m", "flyer", "sim-vehicle", "--sik-radio", str(path),
         "--safety-pilot", "--loop", "asyncio", "--duration", str(HANG_GUARD_S)],
        stdout=subprocess.PIPE, stderr=subprocess.DEVNULL, text=True, env=_env(), cwd=tmp_path)
    try:
        assert proc.stdout is not None
        line = proc.stdout.readline()  # once the pty is linked at PATH
        assert line.startswith("ground radio:"), line
        yield path
    finally:
        proc.terminate()
        proc.wait(10)


def test_run_refuses_a_link_at_another_baud_than_the_ground_radio(sik_vehicle, tmp_path):
    cfg = tmp_path / "sim-sik.yaml"
    cfg.write_text(json.dumps({"vehicle": {  # configs/sim-sik.yaml's link and profile
        "link": f"serial:{sik_vehicle}:115200", "auto_takeoff": {"enabled": False},
        "radio_profile": {"AIR_SPEED": 250, "MAX_WINDOW": 8, "SERIAL_SPEED": 115},
        "params": {}}, "records": {"root": str(tmp_path / "flights")}}))
    done = subprocess.run(
        [sys.executable, "-m", "flyer", "run", "--config", str(cfg), "--duration", "20",
         "--loop", "asyncio"],
        capture_output=True, text=True, env=_env(), cwd=tmp_path, timeout=HANG_GUARD_S)
    err = done.stderr.strip().splitlines()
    assert done.returncode == 2, done.stderr[-2000:]
    assert err[-1] == (
        f"flyer: the ground radio on {sik_vehicle} answered at 57600 baud, not vehicle.link's "
        "115200: flyer would hear nothing through it (noise both ways); set vehicle.link's "
        "baud to 57600, or run `flyer radio apply` to put the ground radio at 115200")
    assert "flight summary" not in done.stderr and "link lost" not in done.stderr
    assert not (tmp_path / "flights").exists()  # no flight was started
