"""configs/rig.yaml, the rig of README's `flyer course --pilot live` and `flyer calibrate
paddles` lines: checked, and both commands run against it as a person would, with its
devices emulated on pseudo-terminals (the paddles, the AHRS head tracker, the platform)
and the four `device:` lines pointed at them, as the file's header says to."""

import json
import os
import subprocess
import sys
import threading
import tty
from pathlib import Path

import yaml
from test_devices_calibration import RIG_POSES, FakePaddleDevice, calibrate

from flyer.cli import main
from flyer.config import load_config
from flyer.devices.protocols import PlatformFrameDecoder, encode_ypr_line

ROOT = Path(__file__).resolve().parents[2]
RIG = ROOT / "configs" / "rig.yaml"


def test_rig_yaml_is_a_rig_and_passes_check_config(capsys):
    assert main(["check-config", str(RIG)]) == 0
    assert "configs/rig.yaml: OK" in capsys.readouterr().out
    cfg = load_config(RIG)
    p, h, pf = cfg.inputs.paddles, cfg.inputs.head, cfg.feedback.platform
    assert p.source == "serial" and p.serial.device.startswith("/dev/serial/by-id/")
    assert p.joystick.device == "/dev/input/js0"  # the RC baseline, one line away
    assert h.source == "ahrs" and h.serial.device.startswith("/dev/serial/by-id/")
    assert pf.output == "serial" and pf.serial.device.startswith("/dev/serial/by-id/")
    assert cfg.vehicle.link.scheme == "sim" and cfg.vehicle.params["WPNAV_ACCEL"] == 1000


def _rig_on(tmp_path: Path, paddles: str, head: str = "", platform: str = "") -> Path:
    """A copy of configs/rig.yaml with its device lines pointed at these ports."""
    data = yaml.safe_load(RIG.read_text())
    data["inputs"]["paddles"]["serial"]["device"] = paddles
    if head:
        data["inputs"]["head"]["serial"]["device"] = head
    if platform:
        data["feedback"]["platform"]["serial"]["device"] = platform
    data["records"]["root"] = str(tmp_path / "flights")
    path = tmp_path / "my-rig.yaml"
    path.write_text(yaml.safe_dump(data))
    return path


def test_calibrate_paddles_against_the_rig(tmp_path):
    """README: `flyer calibrate paddles --config configs/rig.yaml`."""
    device = FakePaddleDevice()
    try:
        cfg = _rig_on(tmp_path, device.path)
        out_path = tmp_path / "calibrated.yaml"
        code, _out, err = calibrate("--config", str(cfg), "--hold-s", "0.3", "--write",
                                   str(out_path), poses=RIG_POSES, device=device)
    finally:
        device.close()
    assert code == 0, err
    assert "Traceback" not in err
    p = load_config(out_path).inputs.paddles
    assert (p.left.neutral_deg, p.left.sign, p.right.neutral_deg, p.right.sign) == (
        100, 1, -20, -1)


class _Pty:
    """A serial device on a pty: `feed` writes lines into it, or it reads what flyer sends."""

    def __init__(self, feed: bytes = b"") -> None:
        self.master, self.slave = os.openpty()
        tty.setraw(self.slave)
        self.path = os.ttyname(self.slave)
        self.feed = feed
        self.received = bytearray()
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._run, daemon=True)
        self._thread.start()

    def _run(self) -> None:
        os.set_blocking(self.master, False)
        while not self._stop.wait(0.02):
            try:
                if self.feed:
                    os.write(self.master, self.feed)
                else:
                    self.received += os.read(self.master, 4096)
            except (BlockingIOError, InterruptedError):
                continue
            except OSError:
                return

    def close(self) -> None:
        self._stop.set()
        self._thread.join(1)
        os.close(self.master)
        os.close(self.slave)


def test_a_live_course_on_the_rig_with_its_devices_on_ptys(tmp_path):
    """README: `flyer course --pilot live --config configs/rig.yaml --course course.yaml
    --subject S01`, the hands level (a person flying straight), the head looking ahead:
    the session steers for --max-time, is written, and says which input flew it; the
    platform's port got platform frames."""
    course = tmp_path / "course.yaml"
    assert main(["course", "generate", "--count", "3", "--out", str(course)]) == 0
    paddles = FakePaddleDevice()
    head = _Pty(feed=encode_ypr_line(140.0, 0.0, 0.0))
    platform = _Pty()
    try:
        cfg = _rig_on(tmp_path, paddles.path, head.path, platform.path)
        session = tmp_path / "s01.json"
        env = {**os.environ, "PYTHONPATH": str(ROOT)}
        done = subprocess.run(
            [sys.executable, "-m", "flyer", "course", "--pilot", "live", "--config", str(cfg),
             "--course", str(course), "--subject", "S01", "--max-time", "3",
             "--view", "127.0.0.1:0", "--json", str(session)],
            capture_output=True, text=True, timeout=120, env=env, cwd=tmp_path,
            stdin=subprocess.DEVNULL)  # fmt: skip
    finally:
        paddles.close()
        head.close()
        platform.close()
    assert done.returncode == 0, done.stderr[-3000:]
    assert "Traceback" not in done.stderr
    assert "serial input, 3 waypoints" in done.stderr
    record = json.loads(session.read_text())
    assert record["subject"] == "S01" and record["input"] == "birdly"
    assert record["paddles_source"] == "serial" and record["stopped_by"] == "time up"
    summary = json.loads((Path(record["flight_dir"]) / "summary.json").read_text())
    devices = summary["devices"]
    assert devices["paddles"]["frames_in"] > 50 and devices["head"]["frames_in"] > 10
    assert devices["paddles"]["rejected"] == {} == devices["head"]["rejected"]
    # the person felt the flight: platform frames on its port, the fan blowing at speed
    frames = PlatformFrameDecoder().feed(bytes(platform.received))
    assert len(frames) > 30 and max(f.fan_duty for f in frames) > 0.3
