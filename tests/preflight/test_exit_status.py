"""`flyer preflight`'s exit status when it cannot give a verdict: Ctrl-C and a defect of
ours are a failure (2) with one line, never READY (0) and never a traceback."""

import os
import signal
import subprocess
import sys
from pathlib import Path

import yaml

import flyer.preflight.checks as checks_module
from flyer.cli import main

ROOT = Path(__file__).resolve().parents[2]
SIM_YAML = str(ROOT / "configs" / "sim.yaml")


def test_ctrl_c_while_it_listens_is_no_verdict_and_exit_2():
    env = {**os.environ, "PYTHONUNBUFFERED": "1"}
    proc = subprocess.Popen(
        [sys.executable, "-m", "flyer", "preflight", "--config", SIM_YAML, "--wait-s", "60"],
        cwd=ROOT, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, env=env)
    try:
        assert proc.stderr is not None
        for line in proc.stderr:  # the progress line says it is listening: Ctrl-C now
            if "link: listening" in line:
                break
        proc.send_signal(signal.SIGINT)
        out, err = proc.communicate(timeout=60)
    finally:
        if proc.poll() is None:
            proc.kill()
    assert proc.returncode == 2, (out, err)
    assert "INTERRUPTED: nothing verified" in out
    assert "READY" not in out and "Traceback" not in out + err


def test_an_unexpected_error_in_the_checks_is_one_line_and_exit_2(monkeypatch, capsys):
    def broken(cfg, obs):
        raise ValueError("cannot convert float NaN to integer")

    monkeypatch.setattr(checks_module, "run_checks", broken)
    status = main(["preflight", "--config", SIM_YAML, "--devices-s", "0.3", "--wait-s", "8"])
    out = capsys.readouterr().out
    assert status == 2
    lines = out.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("FAILED:"), out
    assert "ValueError: cannot convert float NaN to integer" in lines[0]
    assert "READY" not in out


def test_ctrl_c_in_the_checks_is_no_verdict(monkeypatch, capsys):
    def interrupted(cfg, obs):
        raise KeyboardInterrupt

    monkeypatch.setattr(checks_module, "run_checks", interrupted)
    status = main(["preflight", "--config", SIM_YAML, "--devices-s", "0.3", "--wait-s", "8"])
    assert status == 2
    assert capsys.readouterr().out.startswith("INTERRUPTED")


def test_run_still_lands_and_exits_0_on_ctrl_c(tmp_path):
    """`flyer run`'s Ctrl-C is its normal end (it lands the session, exit 0): unchanged."""
    data = yaml.safe_load(Path(SIM_YAML).read_text())
    data["records"] = {"enabled": False}
    cfg = tmp_path / "sim.yaml"
    cfg.write_text(yaml.safe_dump(data))
    env = {**os.environ, "PYTHONUNBUFFERED": "1"}
    proc = subprocess.Popen(
        [sys.executable, "-m", "flyer", "run", "--config", str(cfg), "--duration", "120"],
        cwd=ROOT, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True, env=env)
    try:
        assert proc.stdout is not None
        seen = []
        for line in proc.stdout:
            seen.append(line)
            if "heartbeat" in line.lower() or "connected" in line.lower():
                break
        proc.send_signal(signal.SIGINT)
        out, _ = proc.communicate(timeout=60)
    finally:
        if proc.poll() is None:
            proc.kill()
    assert proc.returncode == 0, "".join(seen) + out
    assert "Traceback" not in out


def test_a_missing_sim_key_file_is_one_line_at_load_exit_2(tmp_path, capsys):
    data = yaml.safe_load(Path(SIM_YAML).read_text())
    data["sim"]["signing_key_file"] = str(tmp_path / "vehicle.key")  # not there
    cfg = tmp_path / "sim.yaml"
    cfg.write_text(yaml.safe_dump(data))
    status = main(["preflight", "--config", str(cfg)])
    err = capsys.readouterr().err
    assert status == 2
    assert f"sim.signing_key_file: {tmp_path / 'vehicle.key'}: not there" in err
    assert "Traceback" not in err and len(err.strip().splitlines()) == 1


async def test_a_key_file_gone_after_load_is_the_link_line_not_a_group(tmp_path):
    """Deleted between load and start: the embedded vehicle's error is the link's FAIL."""
    from flyer.config import load_config
    from flyer.preflight.checks import run_checks
    from flyer.preflight.observe import observe

    cfg = load_config(Path(SIM_YAML))
    gone = str(tmp_path / "vehicle.key")
    cfg = cfg.model_copy(update={"sim": cfg.sim.model_copy(update={"signing_key_file": gone})})
    obs = await observe(cfg, lambda text: None, wait_s=2, devices_s=0.2)
    link = {c.name: c for c in run_checks(cfg, obs)}["link"]
    assert link.status == "FAIL" and gone in link.reason and "cannot read" in link.reason
