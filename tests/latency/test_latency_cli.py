"""`flyer latency-test` and `flyer echo` as a user runs them."""

import asyncio
import csv
import importlib.util
import json
import os
import signal
import subprocess
import sys
import tty
from pathlib import Path

import pytest

from flyer.cli import main
from flyer.commands.latency_test import LinkSpec, parse_link, run_sweep

ROOT = Path(__file__).resolve().parents[2]


def _flyer(*args: str, env_extra: dict | None = None, **kw) -> subprocess.Popen:
    env = {**os.environ, "PYTHONPATH": str(ROOT), **(env_extra or {})}
    return subprocess.Popen(
        [sys.executable, "-m", "flyer", *args],
        stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, env=env, cwd=ROOT, **kw,
    )  # fmt: skip


@pytest.fixture
def echo_server():
    proc = _flyer("echo", "--listen", "127.0.0.1:0", "--duration", "60")
    line = proc.stderr.readline()
    assert "listening on 127.0.0.1:" in line, line
    port = int(line.split("127.0.0.1:")[1].split()[0])
    yield proc, port
    if proc.poll() is None:
        proc.kill()
        proc.wait()


def test_latency_test_against_flyer_echo_on_loopback(echo_server, tmp_path):
    echo, port = echo_server
    out, table_csv, png = tmp_path / "out.json", tmp_path / "out.csv", tmp_path / "out.png"
    plot = ["--plot", str(png)] if importlib.util.find_spec("matplotlib") else []
    proc = _flyer("latency-test", "--link", f"udp:127.0.0.1:{port}", "--rates", "50,100",
                  "--count", "100", "--json", str(out), "--csv", str(table_csv),
                  *plot)  # fmt: skip
    stdout, stderr = proc.communicate(timeout=60)
    assert proc.returncode == 0, stderr[-2000:]
    assert "Traceback" not in stderr
    assert "[1/2] 50 Hz" in stderr and "[2/2] 100 Hz" in stderr  # progress while it ran
    assert "rtt med" in stdout  # the table
    result = json.loads(out.read_text())
    assert [r["rate_hz"] for r in result["rows"]] == [50.0, 100.0]
    for row in result["rows"]:
        assert row["sent"] == row["received"] == 100
        assert row["loss_pct"] == 0.0
        assert row["duplicated"] == 0 and row["corrupt"] == 0
        # measured, not judged: how long loopback takes is the machine's load (make bench)
        assert 0.0 < row["rtt_ms"]["median"] <= row["rtt_ms"]["p95"] < 60_000.0
    assert result["radio"] is None
    rows = list(csv.DictReader(table_csv.open()))
    assert [r["received"] for r in rows] == ["100", "100"]
    if plot:  # the optional extra: `make test` installs it, so CI draws the figure
        assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    echo.send_signal(signal.SIGINT)
    _, echo_err = echo.communicate(timeout=10)
    assert echo.returncode == 0
    assert "200 datagrams echoed to 1 peer" in echo_err


def test_loopback_radio_gives_a_radio_round_trip(tmp_path):
    out = tmp_path / "radio.json"
    code = main(["latency-test", "--rates", "10,40", "--count", "25", "--json", str(out)])
    assert code == 0
    result = json.loads(out.read_text())
    assert result["link"] == "loopback-radio"
    assert result["radio"]["window_ms"] == pytest.approx(113.376)
    for row in result["rows"]:
        assert row["received"] == 25 and row["loss_pct"] == 0.0
        # the TDM windows: tens to a couple of hundred ms, nothing like a socket's 0.1 ms
        assert 20 < row["rtt_ms"]["median"] < 300
        assert row["radio"]["dropped"] == 0


def test_loopback_radio_overload_shows_in_the_result(tmp_path):
    out = tmp_path / "over.json"
    code = main(["latency-test", "--rates", "60", "--count", "90", "--size", "200",
                 "--json", str(out)])  # fmt: skip
    assert code == 0
    (row,) = json.loads(out.read_text())["rows"]
    # 12 kB/s offered each way to a radio that carries under 3 kB/s
    assert row["radio"]["max_queue_bytes"] > 1500
    assert row["radio"]["buffer_dropped"] > 0 and row["loss_pct"] > 30
    assert row["radio"]["dropped"] >= row["radio"]["buffer_dropped"]


@pytest.mark.parametrize(
    "args,expect",
    [
        (["--link", "tcp:1.2.3.4:5"], "--link: must be loopback-radio"),
        (["--link", "udp:127.0.0.1:0"], "--link: udp needs the echo's port"),
        (["--rates", "5,abc"], "--rates: 'abc' is not a number"),
        (["--rates", "0"], "--rates: each rate must be in (0, 1000] Hz"),
        (["--count", "0"], "--count: must be 1..1000000"),
        (["--size", "5"], "--size: must be 18..255 bytes"),
        (["--loss-pct", "150"], "radio: loss must be 0..100 %"),
        (["--air-rate-kbps", "1", "--max-window-ms", "5"], "cannot hold one packet"),
        (["--json", "/nonexistent/dir/x.json"], "--json /nonexistent/dir/x.json: no such"),
    ],
)
def test_user_mistakes_are_one_line_and_exit_2(args, expect, capsys):
    assert main(["latency-test", *args]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and expect in err[0], err


@pytest.mark.parametrize("command", ["latency-test", "echo"])
def test_help_prints(command, capsys):
    with pytest.raises(SystemExit) as exit_:
        main([command, "--help"])
    assert exit_.value.code == 0
    assert "--loss-pct" in capsys.readouterr().out or command == "echo"


def test_unreachable_serial_device_is_one_line(capsys):
    assert main(["latency-test", "--link", "serial:/dev/nonexistent-radio:57600",
                 "--count", "1", "--rates", "10"]) == 2  # fmt: skip
    err = capsys.readouterr().err
    assert "flyer latency-test: serial:/dev/nonexistent-radio:57600:" in err
    assert "Traceback" not in err


def test_plot_without_matplotlib_is_one_line(tmp_path):
    fake = tmp_path / "nompl" / "matplotlib"
    fake.mkdir(parents=True)
    (fake / "__init__.py").write_text("raise ImportError('no matplotlib here')\n")
    proc = _flyer("latency-test", "--plot", str(tmp_path / "x.png"),
                  env_extra={"PYTHONPATH": f"{fake.parent}{os.pathsep}{ROOT}"})
    _, err = proc.communicate(timeout=30)
    assert proc.returncode == 2
    lines = err.strip().splitlines()
    assert len(lines) == 1 and "--plot needs matplotlib: pip install 'flyer[plot]'" in lines[0]


def test_echo_refuses_a_bad_address(capsys):
    assert main(["echo", "--listen", "nonsense"]) == 2
    assert "--listen: must be HOST:PORT" in capsys.readouterr().err


def test_echo_on_a_port_in_use_is_one_line(echo_server):
    _, port = echo_server
    proc = _flyer("echo", "--listen", f"127.0.0.1:{port}", "--duration", "1")
    _, err = proc.communicate(timeout=20)
    assert proc.returncode == 2
    assert err.strip().splitlines() == [
        f"flyer echo: cannot listen on 127.0.0.1:{port}: Address already in use"
    ]


async def test_serial_loopback_plug_on_a_pseudo_terminal():
    """A radio with TX tied to RX, played by a pty that writes back what it reads."""
    master, slave = os.openpty()
    tty.setraw(slave)
    loop = asyncio.get_running_loop()

    def plug() -> None:
        try:
            data = os.read(master, 4096)
        except OSError:
            return
        os.write(master, data)

    loop.add_reader(master, plug)
    try:
        spec = parse_link(f"serial:{os.ttyname(slave)}:115200")
        assert spec == LinkSpec("serial", device=os.ttyname(slave), baud=115200)
        result = await run_sweep(spec, [50.0], 40, 30)
    finally:
        loop.remove_reader(master)
        os.close(master)
        os.close(slave)
    (row,) = result["rows"]
    assert row["sent"] == 40 and row["received"] == 40 and row["corrupt"] == 0
    assert row["rtt_ms"]["median"] < 50
