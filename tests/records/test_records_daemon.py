"""A simulated flight's folder, read back by pymavlink's own tlog reader; a SIGKILL."""

import itertools
import json
import os
import signal
import subprocess
import sys
import time
from collections import Counter
from pathlib import Path

import yaml
from pymavlink import mavutil

from flyer.config import load_config
from flyer.daemon import Phase
from flyer.records.events import read_events
from flyer.records.replay import summarise_flight
from flyer.records.tlog import LINK_SENT, LINK_VEHICLE, read_tlog

ROOT = Path(__file__).resolve().parents[2]


def _pymavlink_read(path: Path) -> list:
    """Every message of a tlog through mavutil.mavlink_connection (mavlogdump's reader)."""
    conn = mavutil.mavlink_connection(str(path))
    out = []
    try:
        while (msg := conn.recv_match()) is not None:
            if msg.get_type() != "BAD_DATA":
                out.append(msg)
    finally:
        conn.close()
    return out


async def test_flight_tlog_has_every_packet_both_ways_for_pymavlink(fly, make_config, tmp_path):
    cfg = make_config(records={"root": str(tmp_path)})
    t_start_unix = time.time()
    flight = await fly(cfg)
    await flight.until(lambda: flight.daemon.phase == Phase.STEER, 20, "steering")
    steer_mono = time.monotonic()
    await flight.until(lambda: time.monotonic() - steer_mono > 1.0, 5, "1 s of steering")
    summary = await flight.finish()
    t_end_unix = time.time()
    folder = Path(summary["flight_dir"])
    assert folder.parent == tmp_path
    ep = flight.daemon.session.endpoint.stats

    msgs = _pymavlink_read(folder / "flight.tlog")
    by_link = Counter(m._link for m in msgs)
    # Every packet flyer received and every packet it sent, each exactly once.
    assert by_link[LINK_VEHICLE] == ep.packets_in
    assert by_link[LINK_SENT] == ep.packets_out
    # ...each with its time: within the flight, in order per direction.
    stamps = [m._timestamp for m in msgs]
    # the file goes forward in time, both directions together (the tick reads the link
    # once a period: packets are appended after setpoints sent later than they arrived)
    assert stamps == sorted(stamps)
    assert t_start_unix - 0.5 < min(stamps) and max(stamps) < t_end_unix + 0.5
    for link in (LINK_VEHICLE, LINK_SENT):
        ts = [m._timestamp for m in msgs if m._link == link]
        assert ts == sorted(ts)
    # The vehicle's telemetry, as the vehicle sent it (its system id)...
    from_vehicle = Counter(m.get_type() for m in msgs if m._link == LINK_VEHICLE)
    assert from_vehicle["HEARTBEAT"] >= 2 and from_vehicle["ATTITUDE"] > 100
    assert {m.get_srcSystem() for m in msgs if m._link == LINK_VEHICLE} == {1}
    # ...and flyer's setpoints: as many as the vehicle received, with the same velocities.
    sent = [m for m in msgs if m._link == LINK_SENT
            and m.get_type() == "SET_POSITION_TARGET_LOCAL_NED"]  # fmt: skip
    got = list(flight.vehicle.setpoints)
    assert len(sent) == summary["commands_sent"] == len(got)
    assert [round(m.vx, 4) for m in sent] == [round(r.vx_mps, 4) for r in got]

    # Our own reader agrees with pymavlink's, packet for packet.
    # (pymavlink leaves the link number in the stamp's low bits: up to 3 us apart)
    ours = list(read_tlog(folder / "flight.tlog"))
    assert [m.get_type() for _, m in ours] == [m.get_type() for m in msgs]
    assert all(abs(t - m._timestamp) < 5e-6 for (t, _), m in zip(ours, msgs, strict=True))

    # The events: phases, one command event per setpoint, statustexts, the clean stop.
    events = list(read_events(folder / "events.jsonl"))
    kinds = Counter(e["kind"] for e in events)
    assert kinds["command"] == summary["commands_sent"]
    phases = [e["phase"] for e in events if e["kind"] == "phase"]
    assert "steer" in phases and phases[-1] == "stopping"
    assert kinds["statustext"] >= 1 and kinds["input"] > 10 and kinds["feedback"] > 10
    assert kinds["latency"] >= 2 and "rtt_ms" in next(e for e in events if e["kind"] == "latency")
    assert events[0]["kind"] == "start" and events[-1] == {**events[-1], "kind": "stop",
                                                          "clean": True}  # fmt: skip
    assert all(a["t"] <= b["t"] + 0.5 for a, b in itertools.pairwise(events))

    assert load_config(folder / "config.yaml") == cfg
    written = json.loads((folder / "summary.json").read_text())
    assert written["commands_sent"] == summary["commands_sent"]
    assert written["records"]["dropped_packets"] == 0

    # flyer replay's view of the same flight agrees with the daemon's.
    s = summarise_flight(folder)
    assert s["clean_exit"] is True
    assert s["setpoints_sent"] == summary["commands_sent"]
    flown_m = summary["distance_flown_m"]
    assert flown_m > 10 and abs(s["distance_m"] - flown_m) < 0.1 * flown_m + 2
    assert s["vehicle_modes"][-1] == "GUIDED"
    assert s["commands"]["MAV_CMD_NAV_TAKEOFF"]["results"]["ACCEPTED"] == 1


def _config(tmp_path: Path) -> Path:
    data = yaml.safe_load((ROOT / "configs" / "sim.yaml").read_text())
    data["sim"].update({"ekf_ready_s": 0.5, "takeoff_refuse_s": 0.5})
    data["records"]["root"] = str(tmp_path / "flights")
    path = tmp_path / "sim.yaml"
    path.write_text(yaml.safe_dump(data))
    return path


def test_sigkill_mid_flight_leaves_files_readable_to_its_last_second(tmp_path):
    env = {**os.environ, "PYTHONPATH": str(ROOT)}
    log_path = tmp_path / "stderr.txt"
    with open(log_path, "w") as log_file:
        proc = subprocess.Popen(
            [sys.executable, "-m", "flyer", "run", "--config", str(_config(tmp_path))],
            stdin=subprocess.DEVNULL, stdout=subprocess.DEVNULL, stderr=log_file, env=env,
            cwd=tmp_path,
        )  # fmt: skip
    try:
        # Kill mid-flight: once the live files show it flying (steering, and over 300
        # packets in the tlog), right after seeing the tlog grow. Waiting on what flyer
        # wrote, not on a fixed sleep, holds on a busy machine too.
        seen, t_end = 0, time.monotonic() + 90.0
        while True:
            assert proc.poll() is None, "flyer ended by itself: " + log_path.read_text()[-2000:]
            assert time.monotonic() < t_end, "never flew: " + log_path.read_text()[-2000:]
            folders = list((tmp_path / "flights").glob("*"))
            if folders and (folders[0] / "flight.tlog").exists():
                now = sum(1 for _ in read_tlog(folders[0] / "flight.tlog"))
                steering = any(e["kind"] == "phase" and "steer" in json.dumps(e)
                               for e in read_events(folders[0] / "events.jsonl"))  # fmt: skip
                if steering and seen > 300 and now > seen:
                    break
                seen = now
            time.sleep(0.25)
        live_last_t = max(t for t, _ in read_tlog(folders[0] / "flight.tlog"))
        t_kill_unix = time.time()
        proc.send_signal(signal.SIGKILL)
        proc.wait(timeout=10)
    finally:
        if proc.poll() is None:
            proc.kill()
    assert proc.returncode == -signal.SIGKILL
    (folder,) = (tmp_path / "flights").iterdir()
    assert not (folder / "summary.json").exists()

    ours = list(read_tlog(folder / "flight.tlog"))
    theirs = _pymavlink_read(folder / "flight.tlog")
    assert len(theirs) == len(ours) > 300
    last_packet_t = max(t for t, _ in ours)
    # everything it had written before the kill is there, up to its last packet
    assert live_last_t <= last_packet_t <= t_kill_unix + 0.05
    # Still sending setpoints and receiving telemetry in its last second.
    last_s = [m for t, m in ours if t > last_packet_t - 1.0]
    assert {"SET_POSITION_TARGET_LOCAL_NED", "ATTITUDE"} <= {m.get_type() for m in last_s}

    # the events log is readable to the same last second as the tlog
    events = list(read_events(folder / "events.jsonl"))
    assert last_packet_t - 1.0 < events[-1]["t"] <= t_kill_unix + 0.05
    assert not any(e["kind"] == "stop" for e in events)

    s = summarise_flight(folder)
    assert s["clean_exit"] is False
    assert s["setpoints_sent"] > 30 and s["duration_s"] > 4


async def test_a_flight_a_failing_task_ended_is_not_a_clean_exit(make_config, tmp_path):
    """A task that fails ends the flight (here the view, on a port another socket holds):
    the daemon still writes summary.json on its way out, and `flyer replay` called that
    "clean exit yes" (issue 24, a 0.03 s flight). The stop event says what ended it."""
    import asyncio
    import socket

    import pytest

    from flyer.daemon import Daemon
    from flyer.records.replay import iter_summary_rows
    from flyer.view.live import attach_live_view
    from flyer.view.server import ViewError

    cfg = make_config(records={"root": str(tmp_path)}, logging={"level": "error"})
    with socket.socket() as taken:
        taken.bind(("127.0.0.1", 0))
        taken.listen()
        port = taken.getsockname()[1]
        daemon = Daemon(cfg)
        attach_live_view(daemon, "127.0.0.1", port)
        with pytest.raises(ExceptionGroup) as failed:
            await asyncio.wait_for(daemon.run(asyncio.Event(), 10.0), 30)
    assert failed.group_contains(ViewError)
    (folder,) = tmp_path.iterdir()
    assert (folder / "summary.json").exists()  # written on the way out, as before
    stop = [e for e in read_events(folder / "events.jsonl") if e["kind"] == "stop"]
    assert len(stop) == 1 and stop[0]["clean"] is False
    assert f"127.0.0.1:{port}: cannot listen" in stop[0]["error"]
    s = summarise_flight(folder)
    assert s["clean_exit"] is False
    rows = dict(iter_summary_rows(s))
    assert rows["clean exit"].startswith("no (ended by an error: --view 127.0.0.1:")
