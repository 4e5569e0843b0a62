"""`flyer preflight`'s exit status when it cannot give a verdict: Ctrl-C and a defect of
ours are a failure (2) with one line, never READY (0) and never a traceback."""

import asyncio
import json
import os
import select
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest
import yaml
from ctrl_c import sigint_as_in_a_terminal

import flyer.preflight.checks as checks_module
import flyer.preflight.observe as observe_module
from flyer.cli import main
from flyer.commands.preflight import INTERRUPTED
from flyer.link.mavlink import LinkError

ROOT = Path(__file__).resolve().parents[2]
SIM_YAML = str(ROOT / "configs" / "sim.yaml")


def _config(tmp_path, base=SIM_YAML, **sections):
    """`base` with each section's keys replaced (one level deep), as a file."""
    data = yaml.safe_load(Path(base).read_text())
    for section, values in sections.items():
        data[section] = {**(data.get(section) or {}), **values}
    path = tmp_path / "flyer.yaml"
    path.write_text(yaml.safe_dump(data))
    return str(path)


def _ctrl_c(argv, *when, merged=False):
    """`python -m flyer *argv`, SIGINT once a line of its progress (stderr, or the merged
    output) contains one of `when` (any case): (exit status, stdout, stderr), the lines
    read included."""
    env = {**os.environ, "PYTHONUNBUFFERED": "1"}
    proc = subprocess.Popen(
        [sys.executable, "-m", "flyer", *argv], cwd=ROOT, stdout=subprocess.PIPE,
        stderr=subprocess.STDOUT if merged else subprocess.PIPE, text=True, env=env,
        preexec_fn=sigint_as_in_a_terminal)
    seen = []
    try:
        stream = proc.stdout if merged else proc.stderr
        assert stream is not None
        for line in stream:
            seen.append(line)
            if any(w.lower() in line.lower() for w in when):
                break
        proc.send_signal(signal.SIGINT)
        out, err = proc.communicate(timeout=60)
    finally:
        if proc.poll() is None:
            proc.kill()
    if merged:
        return proc.returncode, "".join(seen) + out, ""
    return proc.returncode, out, "".join(seen) + err


# (config, its changes, the progress line that says it waits): each wait made long
# (60 s or more) so that the SIGINT surely lands in it, whatever the machine's load
WAITS = {
    "no heartbeat yet": (SIM_YAML, {"vehicle": {"link": "udpout:127.0.0.1:9"}},
                         "link: listening"),
    "the estimator not ready": (SIM_YAML, {"sim": {"ekf_ready_s": 120}},
                                "asking version, parameters"),
    "the devices watched": (str(ROOT / "configs" / "sim-devices.yaml"), {},
                            "paddles: move BOTH paddles"),
}


@pytest.mark.parametrize("wait", list(WAITS))
def test_ctrl_c_while_it_waits_is_no_verdict_and_exit_2(tmp_path, wait):
    base, sections, when = WAITS[wait]
    cfg = _config(tmp_path, base, **sections)
    status, out, err = _ctrl_c(
        ["preflight", "--config", cfg, "--wait-s", "60", "--devices-s", "60"], when)
    assert when in err, err  # it did wait there
    assert status == 2, (out, err)
    assert out.splitlines() == [INTERRUPTED], out
    assert "Traceback" not in err


# (config, its changes, the verdict line, its exit status): a Ctrl-C after the verdict
# changes nothing, whichever the verdict
VERDICTS = {
    "READY": (SIM_YAML, {}, "READY (", 0),
    "NOT READY": (SIM_YAML, {"sim": {"ekf_ready_s": 120}}, "NOT READY (", 2),
}


def _read_fifo(fd: int, proc: subprocess.Popen, timeout_s: float) -> bytes:
    """All a writer writes into the FIFO `fd` (opened non-blocking) until it closes it;
    b"" if `proc` ends without ever writing (a FIFO no writer opened reports nothing)."""
    data, end = b"", time.monotonic() + timeout_s
    while time.monotonic() < end:
        ready, _, _ = select.select([fd], [], [], 0.1)
        chunk = os.read(fd, 65536) if ready else b""
        data += chunk
        if ready and not chunk and data:
            return data  # the writer closed it
        if not data and proc.poll() is not None:
            return b""
        if ready and not chunk:
            time.sleep(0.01)
    raise AssertionError(f"the --json FIFO not closed within {timeout_s} s")


@pytest.mark.parametrize("verdict", list(VERDICTS))
def test_ctrl_c_after_the_verdict_changes_nothing(tmp_path, verdict):
    """Ctrl-C once the verdict is printed: the exit status is the verdict's, the --json
    file is written whole, no INTERRUPTED, no traceback, not ended by the signal. --json
    into a FIFO holds the process after its verdict until this test reads it, so the
    SIGINT surely lands after the verdict and before the end, whatever the machine's load
    (and a second one as it writes its file and exits)."""
    base, sections, line, want = VERDICTS[verdict]
    cfg = _config(tmp_path, base, **sections)
    fifo = tmp_path / "preflight.json"
    os.mkfifo(fifo)
    env = {**os.environ, "PYTHONUNBUFFERED": "1"}
    proc = subprocess.Popen(
        [sys.executable, "-m", "flyer", "preflight", "--config", cfg, "--wait-s", "3",
         "--devices-s", "1", "--json", str(fifo)],
        cwd=ROOT, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, env=env,
        preexec_fn=sigint_as_in_a_terminal)
    fd = -1
    try:
        assert proc.stdout is not None
        seen = []
        for out_line in proc.stdout:  # the checks' lines, then the verdict
            seen.append(out_line)
            if out_line.startswith(line):
                break
        else:
            raise AssertionError(f"no verdict {line!r}: {''.join(seen)}")
        proc.send_signal(signal.SIGINT)  # it waits to open the FIFO, or is on its way there
        fd = os.open(fifo, os.O_RDONLY | os.O_NONBLOCK)
        doc = _read_fifo(fd, proc, 60)
        proc.send_signal(signal.SIGINT)  # on its way out (or gone: then nothing)
        out, err = proc.communicate(timeout=60)
    finally:
        if fd >= 0:
            os.close(fd)
        if proc.poll() is None:
            proc.kill()
            proc.wait()
    out = "".join(seen) + out
    assert proc.returncode == want, (proc.returncode, out, err)
    assert INTERRUPTED not in out and "Traceback" not in out + err, (out, err)
    assert doc, "the --json file was never written"
    written = json.loads(doc)
    assert written["verdict"].startswith(line) and written["exit_status"] == want


# `flyer preflight` as `python -m flyer` runs it, held in the interpreter's teardown (an
# object of __main__ whose finalizer waits on a FIFO: the modules are torn down after
# CPython has put handled signals back to their default action)
HELD_IN_TEARDOWN = r"""
import os, select, sys
hold = sys.argv.pop(1)
class Hold:
    def __del__(self, os=os, select=select, hold=hold):
        fd = os.open(hold, os.O_RDONLY | os.O_NONBLOCK)  # a reader before the word
        os.write(2, b"HELD IN TEARDOWN\n")
        select.select([fd], [], [])  # until the test writes
        os.close(fd)
_hold = Hold()
from flyer.cli import main
raise SystemExit(main())
"""


def test_ctrl_c_in_the_exits_teardown_is_not_its_end(tmp_path):
    """READY printed, the process tearing down: a Ctrl-C there ended it by the signal
    (exit -2 here, 130 in a shell) with no word; the verdict's status stands."""
    hold = tmp_path / "hold"
    os.mkfifo(hold)
    env = {**os.environ, "PYTHONUNBUFFERED": "1"}
    proc = subprocess.Popen(
        [sys.executable, "-c", HELD_IN_TEARDOWN, str(hold), "preflight", "--config", SIM_YAML,
         "--wait-s", "10", "--devices-s", "1"],
        cwd=ROOT, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, env=env,
        preexec_fn=sigint_as_in_a_terminal)
    try:
        assert proc.stderr is not None
        seen = []
        for line in proc.stderr:
            seen.append(line)
            if "HELD IN TEARDOWN" in line:
                break
        else:
            raise AssertionError("never reached its teardown: " + "".join(seen[-20:]))
        proc.send_signal(signal.SIGINT)
        try:  # let it go on (ENXIO: nobody reads the FIFO any more: the signal ended it)
            fd = os.open(hold, os.O_WRONLY | os.O_NONBLOCK)
            os.write(fd, b"x")
            os.close(fd)
        except OSError:
            pass
        out, err = proc.communicate(timeout=60)
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait()
    assert proc.returncode == 0, (proc.returncode, out, "".join(seen) + err)
    assert any(ln.startswith("READY (") for ln in out.splitlines()), out
    assert INTERRUPTED not in out and "Traceback" not in out + err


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
    cfg = _config(tmp_path, records={"enabled": False})
    status, out, _ = _ctrl_c(["run", "--config", cfg, "--duration", "120"], "heartbeat",
                             "connected", merged=True)  # fmt: skip
    assert status == 0, out
    assert "Traceback" not in out


def test_a_missing_sim_key_file_is_one_line_at_load_exit_2(tmp_path, capsys):
    cfg = _config(tmp_path, sim={"signing_key_file": str(tmp_path / "vehicle.key")})  # not there
    status = main(["preflight", "--config", cfg])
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


async def _cancelled_observe(monkeypatch, fake_vehicle, ready: asyncio.Event) -> object:
    """observe() with `fake_vehicle` for its vehicle side and no device: cancelled once
    `ready` is set (as asyncio.run cancels it on Ctrl-C); what it then raised or returned."""
    from flyer.config import load_config

    async def no_devices(cfg, window_s, say):
        return []

    monkeypatch.setattr(observe_module, "_vehicle", fake_vehicle)
    monkeypatch.setattr(observe_module, "observe_devices", no_devices)
    task = asyncio.create_task(observe_module.observe(load_config(Path(SIM_YAML)), print))
    await ready.wait()
    task.cancel()
    try:
        return await task
    except asyncio.CancelledError as exc:
        return exc


async def test_a_cancel_while_the_observation_winds_down_is_not_swallowed(monkeypatch):
    """Everything seen, the group ends its tasks (the embedded vehicle, the link) and
    Ctrl-C comes meanwhile: the cancel is the caller's, not a verdict's."""
    stopping, release = asyncio.Event(), asyncio.Event()

    async def fake_vehicle(cfg, obs, say, tg, *args):
        async def link():  # stops a moment after it is told to, as a transport closes
            try:
                await asyncio.Event().wait()
            except asyncio.CancelledError:
                stopping.set()
                await release.wait()
                raise

        tg.create_task(link())

    async def release_after_the_cancel():
        await stopping.wait()
        for _ in range(3):  # the cancel reaches the group's wait for its tasks first
            await asyncio.sleep(0)
        release.set()

    helper = asyncio.create_task(release_after_the_cancel())
    got = await _cancelled_observe(monkeypatch, fake_vehicle, stopping)
    await helper
    assert isinstance(got, asyncio.CancelledError), got


async def test_a_cancel_with_a_link_error_on_the_way_out_is_not_swallowed(monkeypatch):
    """Ctrl-C while it listens, and the link ends with its own error as it is stopped:
    still the cancel, not a link FAIL and a verdict."""
    listening = asyncio.Event()

    async def fake_vehicle(cfg, obs, say, tg, *args):
        async def link():
            try:
                await asyncio.Event().wait()
            except asyncio.CancelledError:
                raise LinkError("closed while stopping") from None

        tg.create_task(link())
        listening.set()
        await asyncio.Event().wait()

    got = await _cancelled_observe(monkeypatch, fake_vehicle, listening)
    assert isinstance(got, asyncio.CancelledError), got
