"""`flyer run` with a profile the vehicle will not take: one line, exit 2, never armed."""

import json
import os
import subprocess
import sys
from pathlib import Path

import yaml

ROOT = Path(__file__).resolve().parents[2]


def test_flyer_run_exits_2_when_the_profile_cannot_be_set(tmp_path):
    data = yaml.safe_load((ROOT / "configs" / "sim.yaml").read_text())
    data["vehicle"]["params"] = {"WPNAV_ACCELL": 800}  # a typo of WPNAV_ACCEL
    data["records"]["root"] = str(tmp_path / "flights")
    cfg = tmp_path / "sim.yaml"
    cfg.write_text(yaml.safe_dump(data))
    summary = tmp_path / "s.json"
    proc = subprocess.run(
        [sys.executable, "-m", "flyer", "run", "--config", str(cfg), "--duration", "30",
         "--summary", str(summary)],
        capture_output=True, text=True, timeout=60, cwd=tmp_path,
        env={**os.environ, "PYTHONPATH": str(ROOT)},
    )  # fmt: skip
    assert proc.returncode == 2, proc.stderr[-2000:]
    assert "Traceback" not in proc.stderr
    line = ("vehicle.params.WPNAV_ACCELL: the vehicle has no such parameter "
            "(no PARAM_VALUE after 3 requests)")
    assert proc.stderr.count(line) == 1
    s = json.loads(summary.read_text())
    assert s["vehicle_params"]["failed"] and s["vehicle_params"]["problems"] == [line]
    assert s["duration_s"] < 10  # it ended by itself, not at --duration
    assert s["takeoff"]["done"] is False and s["takeoff"]["refusals"] == {}
    assert s["speed_mps"]["samples"] == 0  # never steered
