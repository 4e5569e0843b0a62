"""`flyer replay`: a flight folder made by hand, with figures known in advance."""

import json
import os
import re
import subprocess
import sys
from pathlib import Path

import pytest
import yaml
from pymavlink.dialects.v20 import ardupilotmega as mav

from flyer.cli import main
from flyer.records.events import encode_event
from flyer.records.replay import summarise_flight
from flyer.records.tlog import LINK_SENT, LINK_VEHICLE, encode_record

ROOT = Path(__file__).resolve().parents[2]
T0 = 1_797_000_000.0
GUIDED = 4


# px4_custom_mode.h: main mode << 16, sub mode << 24
PX4_POSCTL, PX4_AUTO_TAKEOFF, PX4_OFFBOARD = 3 << 16, 4 << 16 | 2 << 24, 6 << 16


def _flight(folder: Path, *, torn: bool = False, lose_every: int = 0, px4: bool = False) -> Path:
    """A 40 s flight: hold 0-5 s, steer 5-35 s flying 10 m/s north climbing 20 -> 35 m,
    stop 35-40 s; TIMESYNC answered after 50 ms; a failsafe; a takeoff refused then done.
    `px4`: its heartbeats are PX4's (POSCTL, AUTO.TAKEOFF at 1 s, OFFBOARD at 5 s)."""
    folder.mkdir(parents=True)
    veh = mav.MAVLink(None, srcSystem=1, srcComponent=1)
    gcs = mav.MAVLink(None, srcSystem=255, srcComponent=190)
    tlog: list[bytes] = []

    def from_vehicle(t: float, msg) -> None:
        data = msg.pack(veh)
        veh.seq = (veh.seq + 1) % 256
        if lose_every and veh.seq % lose_every == 0:
            return  # lost on the radio: the next one shows the gap
        tlog.append(encode_record(t, data, LINK_VEHICLE))

    def sent(t: float, msg) -> None:
        tlog.append(encode_record(t, msg.pack(gcs), LINK_SENT))
        gcs.seq = (gcs.seq + 1) % 256

    takeoff = mav.MAV_CMD_NAV_TAKEOFF
    for i in range(400):  # 10 Hz for 40 s, every packet in time order
        t = T0 + i * 0.1
        if i % 10 == 0:
            armed = mav.MAV_MODE_FLAG_SAFETY_ARMED if i >= 20 else 0
            mode = GUIDED if i >= 10 else 0
            autopilot = mav.MAV_AUTOPILOT_PX4 if px4 else mav.MAV_AUTOPILOT_ARDUPILOTMEGA
            if px4:
                mode = PX4_OFFBOARD if i >= 50 else PX4_AUTO_TAKEOFF if i >= 10 else PX4_POSCTL
            from_vehicle(t, veh.heartbeat_encode(mav.MAV_TYPE_QUADROTOR, autopilot, armed | 1,
                                                  mode, 4))  # fmt: skip
            sent(t, gcs.timesync_encode(0, 1000 + i))
        if i in (20, 25):  # a takeoff refused, then accepted
            sent(t, gcs.command_long_encode(1, 1, takeoff, 0, 0, 0, 0, 0, 0, 0, 22))
            result = mav.MAV_RESULT_FAILED if i == 20 else mav.MAV_RESULT_ACCEPTED
            from_vehicle(t + 0.01, veh.command_ack_encode(takeoff, result))
        # hover at 20 m until 5 s; 300 m north at 10 m/s climbing to 35 m; hover; at 37 s
        # the vehicle's origin resets (a 5 km "jump" no one flew)
        k = min(max(i - 50, 0), 300)
        north = 1.0 * k if i < 370 else 5000.0
        alt = 20.0 + 15.0 * k / 300
        steering = 50 <= i < 350
        from_vehicle(t + 0.02, veh.local_position_ned_encode(i, north, 0.0, -alt, 10, 0, 0))
        from_vehicle(t + 0.02, veh.global_position_int_encode(i, 0, 0, 0, int(alt * 1000),
                                                              0, 0, 0, 0))  # fmt: skip
        from_vehicle(t + 0.02, veh.vfr_hud_encode(0, 10.0 if steering else 0.0, 0, 0, 0, 0))
        if i % 10 == 0:
            from_vehicle(t + 0.05, veh.timesync_encode(5, 1000 + i))
        sent(t + 0.03, gcs.set_position_target_local_ned_encode(
            i, 1, 1, 8, 1479, 0, 0, 0, 10.0, 0, 0, 0, 0, 0, 0, 0))  # fmt: skip
    tlog.sort(key=lambda r: r[:8])  # by stamp, as a live flight writes them
    data = b"".join(tlog)
    events = [
        encode_event(T0, "start", {"controller_mode": "angular_velocity"}),
        encode_event(T0 + 0.0, "phase", {"phase": "hold", "was": "waiting"}),
        encode_event(T0 + 5.0, "phase", {"phase": "steer", "was": "hold"}),
        encode_event(T0 + 12.0, "failsafe", {"failsafe": "input_lost", "state": "start"}),
        encode_event(T0 + 12.5, "failsafe", {"failsafe": "input_lost", "state": "end"}),
        encode_event(T0 + 20.0, "latency", {"rtt_ms_median": 51.0, "loss_pct": 1.5}),
        encode_event(T0 + 3.0, "statustext", {"text": "Takeoff to 22.0 m", "severity": 6}),
        encode_event(T0 + 35.0, "phase", {"phase": "stopping", "was": "steer"}),
    ]
    ev = b"".join(events)
    if torn:
        data = data[:-9]
        ev += b'{"t": 1797000039.9, "kind": "comm'
    else:
        ev += encode_event(T0 + 39.9, "stop", {"clean": True})
        (folder / "summary.json").write_text("{}\n")
    (folder / "flight.tlog").write_bytes(data)
    (folder / "events.jsonl").write_bytes(ev)
    (folder / "config.yaml").write_text(yaml.safe_dump({"controller": {"mode": "attitude"},
                                                        "vehicle": {"target_system": 1}}))
    return folder


def test_summary_has_the_figures_of_the_flight(tmp_path):
    s = summarise_flight(_flight(tmp_path / "f"))
    assert s["clean_exit"] is True
    assert s["duration_s"] == pytest.approx(39.93, abs=0.01)  # the last setpoint
    assert s["controller_mode"] == "attitude"  # config.yaml wins over the start event
    # 300 m north climbing 15 m; the origin reset's 5 km jump is not counted
    assert s["distance_m"] == pytest.approx(300.4, abs=0.2)
    assert s["altitude_basis"] == "steering"
    assert s["altitude_min_m"] == pytest.approx(20.0, abs=0.01)
    assert s["altitude_max_m"] == pytest.approx(35.0, abs=0.06)  # to 34.95 m at 34.9 s
    assert s["mean_speed_mps"] == pytest.approx(10.0)
    assert s["phases_s"] == {"hold": 5.0, "steer": 30.0, "stopping": pytest.approx(4.95, abs=0.06)}
    assert s["vehicle_modes"] == ["STABILIZE", "GUIDED"]
    assert s["setpoints_sent"] == 400 and s["setpoint_rate_hz"] == pytest.approx(10.0, abs=0.01)
    assert s["commands"]["MAV_CMD_NAV_TAKEOFF"] == {
        "sent": 2, "results": {"FAILED": 1, "ACCEPTED": 1},
    }  # fmt: skip
    rtt = s["latency"]["timesync_rtt_ms"]
    assert rtt["n"] == 40 and rtt["median"] == pytest.approx(50.0, abs=0.01)
    assert s["latency"]["last_reported"]["rtt_ms_median"] == 51.0
    assert s["link_loss"]["1/1"]["loss_pct"] == 0.0
    assert s["failsafes"]["count"] == 2
    assert s["failsafes"]["first"][0]["failsafe"] == "input_lost"
    assert s["statustexts"] == ["Takeoff to 22.0 m"]
    assert s["files"]["tlog_bad_packets"] == 0 and s["files"]["events_bad_lines"] == 0


def test_a_px4_flight_names_px4_modes_as_the_live_log_does(tmp_path, capsys):
    # issue 29: replay named PX4's custom modes MODE196608 -> MODE33816576 (ArduCopter's table)
    folder = _flight(tmp_path / "f", px4=True)
    assert summarise_flight(folder)["vehicle_modes"] == ["POSCTL", "AUTO.TAKEOFF", "OFFBOARD"]
    assert main(["replay", str(folder)]) == 0
    table = capsys.readouterr().out
    assert "POSCTL -> AUTO.TAKEOFF -> OFFBOARD" in table and "MODE" not in table


def test_loss_from_sequence_gaps_mavproxy_formula(tmp_path):
    s = summarise_flight(_flight(tmp_path / "f", lose_every=10))
    loss = s["link_loss"]["1/1"]
    # every 10th packet lost: 100 * lost / (received + lost) = 10 %
    assert loss["loss_pct"] == pytest.approx(10.0, abs=0.2)


def test_a_killed_flight_still_summarises(tmp_path):
    s = summarise_flight(_flight(tmp_path / "f", torn=True))
    assert s["clean_exit"] is False
    assert s["files"]["tlog_truncated_bytes"] > 0 and s["files"]["events_truncated_bytes"] > 0
    assert s["setpoints_sent"] >= 399 and s["distance_m"] > 290


def test_garbage_files_give_a_summary_not_a_traceback(tmp_path):
    folder = tmp_path / "junk"
    folder.mkdir()
    (folder / "flight.tlog").write_bytes(os.urandom(20_000))
    (folder / "events.jsonl").write_bytes(os.urandom(5_000))
    (folder / "config.yaml").write_bytes(b"\x00\xff: [")
    s = summarise_flight(folder)
    assert s["setpoints_sent"] >= 0 and s["controller_mode"] is None


def test_flyer_replay_prints_a_table_and_json(tmp_path, capsys):
    folder = _flight(tmp_path / "f")
    assert main(["replay", str(folder)]) == 0
    table = capsys.readouterr().out
    for label in ("duration", "distance", "altitude (steering)", "TIMESYNC round trip",
                  "failsafes", "controller mode", "setpoints sent"):  # fmt: skip
        assert label in table
    assert "20 .. 34.95 m" in table and "median 50 ms" in table
    assert main(["replay", str(folder), "--json"]) == 0
    data = json.loads(capsys.readouterr().out)
    for key in ("duration_s", "distance_m", "altitude_min_m", "altitude_max_m", "latency",
                "failsafes", "commands", "controller_mode", "clean_exit"):  # fmt: skip
        assert key in data


def _rows(capsys, folder: Path) -> dict[str, str]:
    """`flyer replay FOLDER`'s table as {label: value} (two spaces or more between)."""
    assert main(["replay", str(folder)]) == 0
    rows = [re.split(r"\s{2,}", line.strip(), maxsplit=1)
            for line in capsys.readouterr().out.splitlines()]
    return {r[0]: r[1] if len(r) > 1 else "" for r in rows}


def test_a_flight_that_heard_nothing_shows_no_distance_and_no_speed(tmp_path, capsys):
    """A flight whose vehicle never spoke (link none-heard all through) showed `distance
    0 m` and `speed mean / max - / 0 m/s`: figures never measured. Now unknown, both."""
    folder = tmp_path / "deaf"
    folder.mkdir()
    gcs = mav.MAVLink(None, srcSystem=251, srcComponent=190)
    (folder / "flight.tlog").write_bytes(b"".join(
        encode_record(T0 + i, gcs.heartbeat_encode(mav.MAV_TYPE_GCS, 8, 0, 0, 4).pack(gcs),
                      LINK_SENT) for i in range(10)))  # fmt: skip
    (folder / "events.jsonl").write_bytes(encode_event(T0, "phase", {"phase": "waiting"})
                                          + encode_event(T0 + 9.5, "stop", {"clean": True}))
    (folder / "summary.json").write_text("{}\n")
    s = summarise_flight(folder)
    assert s["distance_m"] is None and s["max_speed_mps"] is None
    assert s["mean_speed_mps"] is None
    rows = _rows(capsys, folder)
    assert rows["distance"] == "-" and rows["speed mean (airborne) / max"] == "- / -"


def test_a_corrupt_summary_is_not_a_clean_exit(tmp_path, capsys):
    """A folder whose summary.json is not JSON and whose events hold no stop event said
    `clean exit yes`; docs/records.md asks both a summary and no failure for it."""
    folder = _flight(tmp_path / "f", torn=True)
    (folder / "summary.json").write_text('{"duration_s": 4')
    s = summarise_flight(folder)
    assert s["clean_exit"] is False and s["summary_file"].startswith("unreadable")
    assert _rows(capsys, folder)["clean exit"] == "no (summary.json unreadable (JSONDecodeError))"


def test_the_latency_row_is_the_flights_own_and_the_last_status_is_named_so(tmp_path, capsys):
    """`latency (flyer)` showed the last status line's window (`unknown` once the steering
    had stopped) while the flight's summary.json said 0.6 / 0.8 ms. Both rows now, each
    named for what it is."""
    folder = _flight(tmp_path / "f")
    (folder / "summary.json").write_text(json.dumps(
        {"hand_to_vehicle_ms": 0.6, "vehicle_to_platform_ms": 0.8}))
    s = summarise_flight(folder)
    assert s["latency"]["flight"] == {"hand_to_vehicle_ms": 0.6, "vehicle_to_platform_ms": 0.8}
    rows = _rows(capsys, folder)
    assert rows["latency (flyer, flight)"] == "hand_to_vehicle_ms 0.6, vehicle_to_platform_ms 0.8"
    assert rows["latency (last status)"].startswith("rtt_ms_median 51.0")
    assert "latency (flyer)" not in rows


@pytest.mark.parametrize("what", ["missing", "file", "empty_dir"])
def test_not_a_flight_is_one_line_and_exit_2(tmp_path, what):
    path = tmp_path / "x"
    if what == "file":
        path.write_text("hello")
    elif what == "empty_dir":
        path.mkdir()
    env = {**os.environ, "PYTHONPATH": str(ROOT)}
    proc = subprocess.run([sys.executable, "-m", "flyer", "replay", str(path)],
                          capture_output=True, text=True, env=env, timeout=30)  # fmt: skip
    assert proc.returncode == 2
    lines = proc.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("flyer replay: ") and str(path) in lines[0]
    assert "Traceback" not in proc.stderr
