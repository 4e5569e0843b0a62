"""The command line as a newcomer meets it: every option says what it is for."""

import argparse
import os
import struct
import subprocess
import sys
from pathlib import Path

import pytest
from pymavlink.dialects.v20 import ardupilotmega as mavlink2

from flyer.cli import EXIT_PIPE, _parser, main


def _walk(parser: argparse.ArgumentParser, path: str):
    """(path, action) of every argument of `parser` and of each of its sub-commands."""
    for action in parser._actions:
        if isinstance(action, argparse._SubParsersAction):
            for name, child in action.choices.items():
                yield from _walk(child, f"{path} {name}")
        else:
            yield path, action


def test_every_argument_of_every_sub_command_has_help_text():
    """`flyer X --help` lists each option with a description (issue 24: check-config's
    file, sim-vehicle's --duration, score's --course, plot's options and course generate's
    --count, --spacing, --min-alt, --max-alt had none)."""
    walked = list(_walk(_parser(), "flyer"))
    commands = {path for path, _ in walked}
    assert {"flyer run", "flyer check-config", "flyer sim-vehicle", "flyer score",
            "flyer plot", "flyer course generate", "flyer course report",
            "flyer replay", "flyer echo", "flyer latency-test", "flyer calibrate paddles",
            "flyer preflight"} <= commands  # fmt: skip
    bare = [f"{path} {'/'.join(a.option_strings) or a.dest}" for path, a in walked
            if not (a.help and a.help.strip()) or a.help == argparse.SUPPRESS]
    assert bare == []


ROOT = Path(__file__).resolve().parents[1]


def _flight(folder: Path) -> Path:
    """A flight folder whose tlog holds 20 s of the vehicle flying north at 10 m/s."""
    folder.mkdir()
    vehicle = mavlink2.MAVLink(None, srcSystem=1, srcComponent=1)
    records = [struct.pack(">Q", int((1.7e9 + t) * 1e6))
               + vehicle.local_position_ned_encode(int(t * 1000), 10.0 * t, 0, -30, 0, 0, 0)
               .pack(vehicle) for t in range(20)]  # fmt: skip
    (folder / "flight.tlog").write_bytes(b"".join(records))
    return folder


def _flyer_into_closed_pipe(*args: str, env: dict | None = None) -> subprocess.CompletedProcess:
    """`flyer ARGS | head` where head has already gone: the pipe's reading end is closed
    before flyer starts, so its first write to stdout fails (EPIPE) every time."""
    read_end, write_end = os.pipe()
    os.close(read_end)
    try:
        return subprocess.run([sys.executable, "-m", "flyer", *args], stdout=write_end,
                              stderr=subprocess.PIPE, text=True, timeout=120, cwd=ROOT,
                              env=env or {**os.environ, "PYTHONPATH": str(ROOT)})
    finally:
        os.close(write_end)


@pytest.mark.parametrize("command", ["replay", "score"])
def test_a_reader_that_closes_the_pipe_early_gets_no_traceback(tmp_path, command):
    """`flyer replay DIR | head`, `flyer score ... | head` (issue 24: a BrokenPipeError
    traceback): quiet, and the status a shell gives a process ended by SIGPIPE."""
    folder = _flight(tmp_path / "flight")
    args = ["replay", str(folder)]
    if command == "score":
        course = tmp_path / "C.yaml"
        assert main(["course", "generate", "--count", "3", "--out", str(course)]) == 0
        args = ["score", str(folder), "--course", str(course)]
    done = _flyer_into_closed_pipe(*args)
    assert done.stderr == ""
    assert done.returncode == EXIT_PIPE == 141


def test_python_m_flyer_without_its_dependencies_says_how_in_one_line():
    """`python3.11 -m flyer` outside the venv (issue 24: a ModuleNotFoundError traceback):
    one line pointing at `make setup` and .venv/bin/flyer. The missing dependency is made
    by a None in sys.modules (import fails as if it were not installed)."""
    code = ("import runpy, sys; sys.modules['structlog'] = None; sys.argv = ['flyer', 'run', "
            "'--config', 'configs/sim.yaml']; runpy.run_module('flyer', run_name='__main__')")
    done = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                          timeout=60, cwd=ROOT, env={**os.environ, "PYTHONPATH": str(ROOT)})
    assert done.returncode == 2
    assert "Traceback" not in done.stderr and done.stderr.count("\n") == 1
    assert "structlog" in done.stderr and "make setup" in done.stderr
    assert ".venv/bin/flyer" in done.stderr


def test_check_config_help_says_its_exit_statuses_and_they_are_the_ones_it_gives(capsys):
    """Issue 29: `flyer check-config --help` did not say what its exit status means."""
    with pytest.raises(SystemExit):
        main(["check-config", "--help"])
    text = " ".join(capsys.readouterr().out.split())
    assert "exit status: 0 valid" in text and "2 not valid or not readable" in text
    assert main(["check-config", str(ROOT / "configs/sim.yaml")]) == 0
    assert main(["check-config", str(ROOT / "tests/config/bad/link_udp.yaml")]) == 2
    assert main(["check-config", str(ROOT / "no-such-config.yaml")]) == 2


@pytest.mark.parametrize("command", [["run", "--config", str(ROOT / "configs/sim.yaml")],
                                     ["echo", "--listen", "127.0.0.1:0"], ["sim-vehicle"]])
@pytest.mark.parametrize("seconds", ["0", "-3", "nan"])
def test_a_duration_that_bounds_nothing_is_refused_in_one_line(capsys, command, seconds):
    """`--duration 0` ran `flyer sim-vehicle` until Ctrl-C and `--duration -3` stopped it
    at once; `flyer run` and `flyer echo` refused both. All three refuse them alike now,
    before anything opens."""
    code = main([*command, "--duration", seconds])
    err = capsys.readouterr().err.strip().splitlines()
    assert code == 2
    assert len(err) == 1 and "--duration: must be a positive number of seconds" in err[0]
