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
from ctrl_c import sigint_as_in_a_terminal

from flyer.cli import main
from flyer.commands.latency_sweep import LinkSpec, SweepPlan, parse_link, run_sweep

ROOT = Path(__file__).resolve().parents[2]


def _flyer(*args: str, env_extra: dict | None = None, **kw) -> subprocess.Popen:
    env = {**os.environ, "PYTHONPATH": str(ROOT), **(env_extra or {})}
    return subprocess.Popen(
        [sys.executable, "-m", "flyer", *args],
        stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, env=env, cwd=ROOT,
        preexec_fn=sigint_as_in_a_terminal, **kw,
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
    """The paper's protocol over UDP: flyer echo sends 56-byte feedback at the command rate."""
    echo, port = echo_server
    out, table_csv, png = tmp_path / "out.json", tmp_path / "out.csv", tmp_path / "out.png"
    plot = ["--plot", str(png)] if importlib.util.find_spec("matplotlib") else []
    proc = _flyer("latency-test", "--link", f"udp:127.0.0.1:{port}", "--rates", "20,50",
                  "--seconds", "2", "--warmup", "0.5", "--json", str(out),
                  "--csv", str(table_csv), *plot)  # fmt: skip
    stdout, stderr = proc.communicate(timeout=60)
    assert proc.returncode == 0, stderr[-2000:]
    assert "Traceback" not in stderr
    assert "[1/2] 20 Hz" in stderr and "[2/2] 50 Hz" in stderr  # progress while it ran
    assert "rtt med" in stdout  # the table
    (dev,) = json.loads(out.read_text())["devices"]
    assert dev["protocol"] == "feedback" and dev["reply_size_bytes"] == 56
    assert [r["rate_hz"] for r in dev["rows"]] == [20.0, 50.0]
    for row in dev["rows"]:
        assert row["sent"] == round(2 * row["rate_hz"])
        assert row["loss_pct"] == 0.0 and row["uplink"]["lost"] == row["downlink"]["lost"] == 0
        assert row["duplicated"] == 0 and row["corrupt"] == 0
        # feedback at the command rate: most commands are carried back, each after a wait
        # at the far end for its feedback tick, which the far end reports and the link's
        # round trip leaves out. (How long: under one period when the tick is on time,
        # the pure far end's test; a tick that a busy machine runs late holds it longer:
        # 32 ms at 50 Hz once in `make test-loaded`, so no bound on this real clock.)
        assert row["measured"] > 0.5 * row["sent"]
        assert row["hold_ms"]["max"] > 0 and row["hold_ms"]["max"] <= row["rtt_ms"]["max"]
        assert row["rtt_ms"]["median"] >= row["link_rtt_ms"]["median"]
    assert dev["radio"] is None
    rows = list(csv.DictReader(table_csv.open()))
    assert [r["rate_hz"] for r in rows] == ["20.0", "50.0"]
    if plot:  # the optional extra: `make test` installs it, so CI draws the figure
        assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    echo.send_signal(signal.SIGINT)
    _, echo_err = echo.communicate(timeout=10)
    assert echo.returncode == 0 and "Traceback" not in echo_err
    assert "0 datagrams echoed, " in echo_err and "feedback frames sent to 1 peer" in echo_err


def test_latency_test_echo_protocol_against_flyer_echo(echo_server, tmp_path):
    echo, port = echo_server
    out = tmp_path / "echo.json"
    code = main(["latency-test", "--link", f"udp:127.0.0.1:{port}", "--rates", "50,100",
                 "--count", "100", "--warmup", "0", "--reply-size", "0", "--json", str(out)])
    assert code == 0
    (dev,) = json.loads(out.read_text())["devices"]
    assert dev["protocol"] == "echo"
    for row in dev["rows"]:
        assert row["sent"] == row["received"] == 100 and row["loss_pct"] == 0.0
    echo.send_signal(signal.SIGINT)
    _, echo_err = echo.communicate(timeout=10)
    assert "200 datagrams echoed to 1 peer" in echo_err


def test_loopback_radio_gives_a_radio_round_trip(tmp_path):
    out = tmp_path / "radio.json"
    code = main(["latency-test", "--rates", "10,40", "--seconds", "3", "--warmup", "1",
                 "--json", str(out)])  # fmt: skip
    assert code == 0
    (dev,) = json.loads(out.read_text())["devices"]
    assert dev["link"] == "loopback-radio" and dev["name"] == "sik"
    assert dev["radio"]["window_ms"] == pytest.approx(113.376)
    for row in dev["rows"]:
        assert row["sent"] == round(3 * row["rate_hz"]) and row["loss_pct"] == 0.0
        # the TDM windows, on the radio model's own clock: tens to a few hundred ms
        assert 20 < row["rtt_ms"]["median"] < 400
        assert row["radio"]["dropped"] == 0


def test_loopback_radio_feedback_saturates_the_downlink_at_60_hz(tmp_path):
    """56-byte feedback at 60 Hz is 3360 B/s against a stock SiK's 2859: the air radio's
    buffer fills in the warm-up, then drops; commands (21 B, 1260 B/s) all get there;
    the round trip stays bounded by the idle one plus the buffer's drain time."""
    out = tmp_path / "sat.json"
    code = main(["latency-test", "--rates", "5,60", "--seconds", "6", "--warmup", "5",
                 "--json", str(out)])  # fmt: skip
    assert code == 0
    (dev,) = json.loads(out.read_text())["devices"]
    idle, sat = dev["rows"]
    print(idle["rtt_ms"], sat["rtt_ms"], sat["uplink"], sat["downlink"], dev["queue_check"])
    assert idle["loss_pct"] == 0.0 and idle["radio"]["dropped"] == 0
    assert sat["uplink"]["lost"] == 0
    assert sat["downlink"]["loss_pct"] > 10 and sat["loss_pct"] > 5
    assert sat["radio"]["buffer_dropped"] > 0
    assert sat["radio"]["max_queue_down_bytes"] > dev["radio"]["buffer_bytes"] - 56
    check = dev["queue_check"]
    assert check["within"], check
    assert abs(sat["rtt_trend"]["growth_ms"]) < 100  # full and steady, not growing


def test_three_devices_in_one_run(tmp_path):
    out, png = tmp_path / "fig11.json", tmp_path / "fig11.png"
    plot = ["--plot", str(png)] if importlib.util.find_spec("matplotlib") else []
    code = main(["latency-test", "--radio", "sik,xbee-pro,xbee-wifi", "--rates", "30",
                 "--seconds", "2", "--warmup", "1", "--json", str(out), *plot])  # fmt: skip
    assert code == 0
    result = json.loads(out.read_text())
    assert [d["name"] for d in result["devices"]] == ["sik", "xbee-pro", "xbee-wifi"]
    assert result["paper"]["xbee_wifi_lowest_ms"] == 56.5
    med = {d["name"]: d["rows"][0]["rtt_ms"]["median"] for d in result["devices"]}
    # TDM windows cost the SiK radio most; the Wi-Fi module has no serial line at the laptop
    assert med["xbee-wifi"] < med["xbee-pro"] < med["sik"], med
    if plot:
        assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


def test_the_sik_profile_beside_stock_in_one_run(tmp_path):
    """Fig. 11 with a curve for stock and for the rig's profile (configs/rig.yaml), and one
    given by its S parameters: each its own pair, as `flyer radio apply` leaves it."""
    out, png = tmp_path / "fig11.json", tmp_path / "fig11.png"
    plot = ["--plot", str(png)] if importlib.util.find_spec("matplotlib") else []
    code = main(["latency-test", "--radio",
                 "sik,sik-profile,sik:AIR_SPEED=250,max_window=12,SERIAL_SPEED=115",
                 "--config", str(ROOT / "configs" / "rig.yaml"), "--rates", "30",
                 "--seconds", "3", "--warmup", "1", "--json", str(out), *plot])  # fmt: skip
    assert code == 0
    devices = json.loads(out.read_text())["devices"]
    assert [d["name"] for d in devices] == [
        "sik", "sik-profile", "sik:AIR_SPEED=250,MAX_WINDOW=12,SERIAL_SPEED=115"]
    _stock, profile, other = devices
    assert "rig profile" in profile["label"] and "AIR_SPEED=250" in profile["label"]
    assert "SERIAL_SPEED=115 (ground)" in other["label"]
    assert profile["radio"]["ground_baud"] == other["radio"]["ground_baud"] == 115200
    assert profile["radio"]["baud"] == 57600  # the air radio's: the autopilot's port
    assert profile["radio"]["air_rate_kbps"] == 250 and profile["radio"]["max_window_ms"] == 8
    assert other["radio"]["max_window_ms"] == 12
    # on the model's own clock: the profile's round trip is a fraction of stock's
    med = {d["name"]: d["rows"][0]["rtt_ms"]["median"] for d in devices}
    assert med["sik-profile"] < med["sik"] / 2, med
    assert all(d["rows"][0]["loss_pct"] == 0.0 for d in devices)
    if plot:
        assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


def test_loopback_radio_overload_shows_in_the_result(tmp_path):
    out = tmp_path / "over.json"
    code = main(["latency-test", "--rates", "60", "--count", "90", "--warmup", "0",
                 "--size", "200", "--reply-size", "0", "--json", str(out)])  # fmt: skip
    assert code == 0
    (row,) = json.loads(out.read_text())["devices"][0]["rows"]
    # 12 kB/s offered each way to a radio that carries under 3 kB/s
    assert row["radio"]["max_queue_bytes"] > 1500
    assert row["radio"]["buffer_dropped"] > 0 and row["loss_pct"] > 30
    assert row["radio"]["dropped"] >= row["radio"]["buffer_dropped"]


_SHORT = ["--rates", "30", "--seconds", "1", "--warmup", "0"]


@pytest.mark.parametrize(
    "args,expect",
    [
        (["--link", "tcp:1.2.3.4:5"], "--link: must be loopback-radio"),
        (["--link", "udp:127.0.0.1:0"], "--link: udp needs the echo's port"),
        (["--rates", "5,abc"], "--rates: 'abc' is not a number"),
        (["--rates", "0"], "--rates: each rate must be in (0, 1000] Hz"),
        (["--count", "0"], "--count: must be 1..1000000"),
        (["--size", "5"], "--size: must be 21..255 bytes"),
        (["--size", "5", "--reply-size", "0"], "--size: must be 18..255 bytes"),
        (["--reply-size", "10"], "--reply-size: 0 (echo) or 30..255 bytes"),
        (["--seconds", "0"], "--seconds: must be in (0, 3600]"),
        (["--radio", "sik,foo"], "radio: unknown radio 'foo'"),
        (["--radio", "xbee-wifi", "--max-window-ms", "33"], "--max-window-ms: no such setting"),
        (["--link", "udp:127.0.0.1:9", "--radio", "sik"], "--radio: only with --link"),
        (["--loss-pct", "150"], "radio: loss must be 0..100 %"),
        (["--air-rate-kbps", "1", "--max-window-ms", "5"], "cannot hold one packet"),
        # a buffer smaller than one frame of the test (the model queues whole frames);
        # short runs, so that on the code before (which ran them, 100 % lost) it fails fast
        ([*_SHORT, "--buffer-bytes", "10"], "--buffer-bytes 10: the 10-byte buffer toward "
         "the air cannot hold one 56-byte feedback frame"),
        ([*_SHORT, "--buffer-bytes", "30", "--reply-size", "0", "--size", "40"],
         "--buffer-bytes 30: the 30-byte buffer toward the air cannot hold one 40-byte "
         "command"),
        ([*_SHORT, "--radio", "xbee-pro", "--size", "255", "--reply-size", "0"],
         "radio: xbee-pro: the 202-byte buffer toward the air cannot hold one 255-byte"),
        (["--json", "/nonexistent/dir/x.json"], "--json /nonexistent/dir/x.json: no such"),
        (["--radio", "sik-profile"], "--radio sik-profile: give --config FILE"),
        (["--radio", "sik-profile", "--config", str(ROOT / "configs" / "sim.yaml")],
         "sim.yaml has no vehicle.radio_profile"),
        (["--radio", "sik-profile", "--config", "/nonexistent.yaml"], "--config /nonexistent"),
        (["--radio", "sik:AIR_SPEED=300"], "AIR_SPEED: the firmware refuses 300"),
        (["--radio", "sik:AIR_SPEED=250,MAX_WINDOW=x"], "sik:NAME=VALUE,... with whole numbers"),
        (["--radio", "sik:AIR_SPEED=2,MAX_WINDOW=1"], "cannot hold one packet at 2 kbit/s"),
        (["--radio", "sik:AIR_SPEED=250,AIR_SPEED=64"], "AIR_SPEED given twice"),
        (["--radio", "sik:MAX_WINDOW=8,sik:max_window=8"], "each radio once"),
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
        plan = SweepPlan([50.0], size=30, reply_size=0, warmup_s=0, count=40)
        result = await run_sweep(spec, plan)
    finally:
        loop.remove_reader(master)
        os.close(master)
        os.close(slave)
    (row,) = result["rows"]
    assert row["sent"] == 40 and row["received"] == 40 and row["corrupt"] == 0
    assert row["rtt_ms"]["median"] < 50


def test_echo_feedback_clock_runs_on_uvloop():
    """flyer echo runs on uvloop (flyer.link.runtime's default), whose call_at returns a
    plain Handle without when() for a time under a millisecond away (a tick due now: a
    high rate, or a loop running late); the next command then raised AttributeError in
    the protocol (issue 24: two tracebacks in a normal latency-test). Commands at 5 kHz,
    two in the same loop iteration: feedback goes out and the loop reports no error."""
    pytest.importorskip("uvloop")
    from flyer.commands.echo import _Echo
    from flyer.latency.probe import ProbeDecoder, encode_probe
    from flyer.link.runtime import loop_factory

    factory, name = loop_factory("uvloop")
    assert name == "uvloop"
    loop_errors: list[dict] = []
    sent: list[bytes] = []

    class Transport:
        def sendto(self, data, addr):
            sent.append(data)

    async def main():
        loop = asyncio.get_running_loop()
        loop.set_exception_handler(lambda _loop, ctx: loop_errors.append(ctx))
        echo = _Echo()
        echo.connection_made(Transport())
        peer = ("127.0.0.1", 40000)
        for seq in range(20):  # one feedback tick 0.1 ms after each: due at once
            echo.datagram_received(encode_probe(1, seq, seq, 21, 5000.0, 56), peer)
            echo.datagram_received(encode_probe(1, seq + 100, seq, 21, 5000.0, 56), peer)
            await asyncio.sleep(0.002)
        echo.close()
        return echo

    with asyncio.Runner(loop_factory=factory) as runner:
        echo = runner.run(main())
    assert loop_errors == []
    assert echo.feedback > 0 and echo.errors == 0
    assert any(p.feedback for data in sent for p in ProbeDecoder().feed(data))


def test_baud_sets_both_ends_of_a_profile_device():
    from flyer.latency.devices import device_params, parse_devices

    (name,) = parse_devices("sik:AIR_SPEED=250,MAX_WINDOW=8,SERIAL_SPEED=115")
    params, unused = device_params(name, {"baud": 9600})
    assert unused == [] and params.baud == 9600 and params.ground_baud == 0  # 0: the same
    params, _ = device_params(name, {})
    assert (params.baud, params.ground_baud) == (57600, 115200)


def test_the_row_line_says_why_more_can_come_back_than_were_sent():
    """Issue 29: `50 sent, 53 back` read as a fault; in the paper's protocol what comes back
    are the far end's feedback frames, on its own clock, so the line says so."""
    from flyer.commands.latency_sweep import _one_line

    rtt = {"median": 60.0, "p95": 80.0, "max": 90.0}
    way = {"loss_pct": 0.0}
    feedback = {"sent": 50, "received": 53, "loss_pct": 0.0, "uplink": way, "downlink": way,
                "rtt_ms": rtt}  # fmt: skip
    assert _one_line(feedback).startswith(
        "50 sent, 53 feedback frames back (the far end's own clock, not echoes), loss 0.0 %")
    echo = {"sent": 50, "received": 49, "loss_pct": 2.0, "rtt_ms": rtt}
    assert _one_line(echo).startswith("50 sent, 49 back, loss 2.0 %")
