"""A person flies the course live: the RC baseline's joystick, a scripted js_event device
on a pty, the daemon flying the embedded vehicle; then `flyer course report` reads it."""

import asyncio
import contextlib
import json
import math
import os
import time
import tty

import pytest
import yaml

from flyer.cli import main
from flyer.course.course import course_from_data
from flyer.course.live import LiveScorer, daemon_cue, fly_live_course, input_device
from flyer.course.pilot_model import HumanPilot, PilotParams
from flyer.course.report import SessionError, aggregate, check_session
from flyer.course.scoring import Outcome
from flyer.devices.calibration import axes_for_hands
from flyer.devices.protocols import JS_EVENT_AXIS, JS_EVENT_INIT, encode_js_event

# A short course ahead of home's takeoff: five clouds 40-45 m apart, turning and climbing.
COURSE = {"version": 1, "start": [0, 0, 24],
          "waypoints": [[45, 5, 26], [85, 20, 28], [120, 45, 30], [145, 80, 30],
                        [155, 120, 28]]}  # fmt: skip


class ScriptedStick:
    """A person holding an RC transmitter in joystick mode: they look at the drone (the
    daemon's view of it, as the goggles show), steer at the next cloud as the pilot model
    does, and the stick's axes go out as 8-byte js_event records on a pty."""

    def __init__(self, cfg, course):
        self.master, self.slave = os.openpty()
        tty.setraw(self.slave)
        os.set_blocking(self.master, False)
        self.path = os.ttyname(self.slave)
        self.js = cfg.inputs.paddles.joystick
        self.pilot = HumanPilot(PilotParams(), cfg.controller, seed=3)
        self.course = course
        self.t0 = time.monotonic()
        self.events = 0
        self.daemon = self.live = None

    def write(self, value, kind, number):
        ms = int((time.monotonic() - self.t0) * 1000)
        with contextlib.suppress(BlockingIOError, OSError):
            os.write(self.master, encode_js_event(ms, value, kind, number))
            self.events += 1

    async def run(self):
        for axis in (self.js.roll_axis, self.js.pitch_axis):
            self.write(0, JS_EVENT_AXIS | JS_EVENT_INIT, axis)
        last = time.monotonic()
        while True:
            await asyncio.sleep(0.02)
            now = time.monotonic()
            dt, last = now - last, now
            d = self.daemon
            s = d.session if d is not None else None
            if s is None or not math.isfinite(s.north_m) or self.live.scorer.done:
                continue
            cue = daemon_cue(d, self.course.waypoints[self.live.scorer.scorer.target], now)
            hands = self.pilot.update(cue, now, dt)
            roll, pitch = axes_for_hands(hands.left_deg, hands.right_deg, self.js)
            self.write(roll, JS_EVENT_AXIS, self.js.roll_axis)
            self.write(pitch, JS_EVENT_AXIS, self.js.pitch_axis)

    def close(self):
        for fd in (self.master, self.slave):
            with contextlib.suppress(OSError):
                os.close(fd)


async def test_rc_pilot_flies_the_course_live_and_the_report_reads_the_session(
        make_config, tmp_path, capsys):
    course = course_from_data(COURSE)
    cfg = make_config(inputs={"paddles": {"source": "joystick", "rate_hz": 50}})
    stick = ScriptedStick(cfg, course)
    cfg = make_config(inputs={"paddles": {"source": "joystick", "rate_hz": 50,
                                          "joystick": {"device": stick.path}}})

    def seen(daemon, live):
        stick.daemon, stick.live = daemon, live

    feeder = asyncio.create_task(stick.run())
    stop = asyncio.Event()
    try:
        record, summary = await asyncio.wait_for(fly_live_course(
            cfg, course, stop=stop, subject="S07", view_at=("127.0.0.1", 0),
            course_path="course.yaml", config_path="rig.yaml", on_daemon=seen,
            max_time_s=60.0), 90)
    finally:
        feeder.cancel()
        with contextlib.suppress(asyncio.CancelledError):
            await feeder
        stick.close()

    # The stick flew it: js_event records decoded by flyer's joystick source, and the
    # vehicle received the setpoints flyer sent (up to the 3 stop setpoints, which race
    # the simulated vehicle's own shutdown).
    paddles = summary["devices"]["paddles"]
    assert paddles["source"] == "joystick" and paddles["samples"] > 100
    assert stick.events > 100
    assert 0 <= summary["commands_sent"] - summary["sim_vehicle"]["setpoints"] <= 3
    # ...through the whole course, every waypoint resolved, most of them passed close.
    assert record["completed"] is True and record["stopped_by"] == "course complete"
    assert record["input"] == "rc" and record["mapping"] == "attitude"
    assert record["subject"] == "S07" and record["pilot"] == "live"
    assert len(record["waypoints"]) == len(course.waypoints)
    assert record["not_reached"] == 0
    assert record["passed"] >= 4, record["waypoints"]
    assert record["mean_pct"] > 50.0
    assert record["flight_time_s"] > 10.0
    # The view served the course to whoever watched.
    assert summary["view"]["frame_errors"] == 0

    path = tmp_path / "s07.json"
    path.write_text(json.dumps(record))
    code = main(["course", "report", str(path), "--json", str(tmp_path / "table.json")])
    out, err = capsys.readouterr()
    assert code == 0, err
    assert "attitude" in out and "rc" in out and "71.1 ± 37.0" in out
    rows = json.loads((tmp_path / "table.json").read_text())["rows"]
    assert rows[0]["mapping"] == "attitude" and rows[0]["input"] == "rc"
    assert rows[0]["mean_pct"] == pytest.approx(record["mean_pct"], abs=0.01)


def test_live_scorer_gives_a_waypoint_up_after_its_timeout_and_flies_on():
    course = course_from_data(COURSE)
    sc = LiveScorer(course, waypoint_timeout_s=5.0)
    # hovering at the start, never crossing anything: waypoint 0 is given up at 5 s
    results = [r for t in range(0, 70) for r in sc.update(t * 0.1, 0.0, 0.0, 24.0)]
    assert [(r.index, r.outcome) for r in results] == [(0, Outcome.LOST)]
    # then flying straight through waypoint 1's centre from before its plane
    results = [r for k in range(0, 30) for r in sc.update(7.0 + k * 0.1, 75 + k, 17.5, 28.0)]
    assert results[0].index == 1 and results[0].outcome == Outcome.PASSED
    assert results[0].score_pct > 95.0
    assert sc.progress()["target"] == 2 and sc.progress()["results"][0]["outcome"] == "lost"


def test_input_device_names_the_papers_devices():
    assert input_device("serial") == input_device("ascii") == "birdly"
    assert input_device("joystick") == "rc"
    assert input_device("serial", "sim") == input_device("joystick", "sim") == "simulated"


def _session(subject, mapping, device, scores):
    return {"kind": "flyer-course-session", "version": 1, "subject": subject,
            "mapping": mapping, "input": device, "completed": True,
            "waypoints": [{"score_pct": s} for s in scores]}  # fmt: skip


def test_report_rows_are_table_ii_mean_and_sd_per_mapping_and_device():
    sessions = [check_session(_session(f"S{i}", "attitude", "birdly", [90.0 + i, 100.0]), f"s{i}")
                for i in range(3)]
    sessions.append(check_session(_session("S9", "angular_velocity", "rc", [50.0, 70.0]), "x"))
    rows = aggregate(sessions)
    att, ang = rows
    assert (att["mapping"], att["input"], att["subjects"]) == ("attitude", "birdly", 3)
    assert att["mean_pct"] == pytest.approx(95.5)  # subject means 95, 95.5, 96
    assert att["sd_between_subjects_pct"] == pytest.approx(0.5)
    assert att["paper_mean_pct"] == 97.3 and ang["paper_mean_pct"] == 74.7
    assert ang["sd_between_subjects_pct"] is None  # one subject: no SD


@pytest.mark.parametrize("doc, needle", [
    ([], "not a session"),
    ({"kind": "x", "version": 1}, "kind"),
    (_session("S", "attitude", "rc", [101.0]), "score_pct"),
    (_session("S", "attitude", "rc", [float("nan")]), "score_pct"),
    (_session("", "attitude", "rc", [1.0]), "subject"),
])
def test_report_rejects_a_bad_session_by_name(doc, needle):
    with pytest.raises(SessionError) as exc:
        check_session(doc, "bad.json")
    assert any(needle in p and p.startswith("bad.json") for p in exc.value.problems)


def test_report_cli_says_which_file_is_bad_and_exits_2(tmp_path, capsys):
    good = tmp_path / "good.json"
    good.write_text(json.dumps(_session("S1", "attitude", "rc", [80.0, 60.0])))
    bad = tmp_path / "bad.json"
    bad.write_bytes(b"\xff\xfe not json")
    code = main(["course", "report", str(good), str(bad), str(tmp_path / "missing.json")])
    out, err = capsys.readouterr()
    assert code == 2
    assert "1 session(s), 2 rejected" in out and "70.0" in out
    assert f"{bad}: not JSON" in err and "missing.json: cannot read" in err
    assert "Traceback" not in err
    assert main(["course", "report", str(bad)]) == 2


def test_live_course_with_a_view_port_in_use_is_one_line_exit_2(tmp_path, capsys):
    import socket

    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        s.listen()
        port = s.getsockname()[1]
        course = tmp_path / "c.yaml"
        course.write_text(yaml.safe_dump(COURSE))
        cfg = tmp_path / "rig.yaml"
        cfg.write_text(yaml.safe_dump({"records": {"enabled": False},
                                       "logging": {"level": "error"},
                                       "inputs": {"paddles": {"source": "joystick"}}}))
        code = main(["course", "--pilot", "live", "--config", str(cfg), "--course",
                     str(course), "--view", f"127.0.0.1:{port}", "--max-time", "5"])
    _, err = capsys.readouterr()
    assert code == 2
    assert f"127.0.0.1:{port}: cannot listen" in err and "Traceback" not in err


@pytest.mark.parametrize("source", ["scripted", "none"])
def test_a_live_course_refuses_the_scripted_pilot_in_one_line(tmp_path, capsys, source):
    """`flyer course --pilot live --config configs/sim.yaml` flew the scripted figure-8
    pilot and called it live (issue 24): refused, one line, exit 2, before anything
    starts."""
    course = tmp_path / "c.yaml"
    course.write_text(yaml.safe_dump(COURSE))
    cfg = tmp_path / "sim.yaml"
    cfg.write_text(yaml.safe_dump({"records": {"root": str(tmp_path / "flights")},
                                   "inputs": {"paddles": {"source": source}}}))
    code = main(["course", "--pilot", "live", "--config", str(cfg), "--course", str(course),
                 "--max-time", "5"])
    _, err = capsys.readouterr()
    assert code == 2
    assert err.count("\n") == 1 and f"inputs.paddles.source is {source}" in err
    assert "scripted pilot would fly, not a person" in err
    assert not (tmp_path / "flights").exists()


def _rig_without_paddles(tmp_path):
    """(course, config) files: a rig whose serial paddles are not plugged in."""
    course = tmp_path / "c.yaml"
    course.write_text(yaml.safe_dump(COURSE))
    cfg = tmp_path / "rig.yaml"
    cfg.write_text(yaml.safe_dump({
        "records": {"root": str(tmp_path / "flights")}, "logging": {"level": "error"},
        "inputs": {"paddles": {"source": "serial",
                               "serial": {"device": str(tmp_path / "no-paddles")}}}}))
    return course, cfg


def test_a_live_session_does_not_start_without_the_persons_device(tmp_path, capsys):
    """Issue 29 item 4: with no paddles connected it warned, armed, took off, "steered"
    under the input failsafe and wrote a session at 0 %. Now it waits for the device,
    saying so, and without it starts nothing: one line, exit 2, no flight, no session."""
    course, cfg = _rig_without_paddles(tmp_path)
    session = tmp_path / "S01.json"
    code = main(["course", "--pilot", "live", "--config", str(cfg), "--course", str(course),
                 "--subject", "S01", "--view", "127.0.0.1:0", "--max-time", "5",
                 "--input-wait", "1", "--json", str(session)])
    _, err = capsys.readouterr()
    assert code == 2, err
    assert "waiting for the person's input (serial" in err
    assert "no sample from the person's paddles" in err and "not started" in err
    assert "Traceback" not in err
    assert not session.exists() and not (tmp_path / "flights").exists()


def test_report_leaves_incomplete_sessions_out_unless_asked(tmp_path, capsys):
    """Issue 29 item 4: `flyer course report` counted an unfinished 0 % session as a
    subject. Left out by default, and said how many; --include-incomplete counts it."""
    done = tmp_path / "done.json"
    done.write_text(json.dumps(_session("S1", "attitude", "birdly", [90.0, 80.0])))
    cut = _session("S2", "attitude", "birdly", [0.0, 0.0])
    cut["completed"] = False
    cut_path = tmp_path / "cut.json"
    cut_path.write_text(json.dumps(cut))
    code = main(["course", "report", str(done), str(cut_path)])
    out, err = capsys.readouterr()
    assert code == 0, err
    assert "1 incomplete session(s) left out" in err and "cut.json" in err
    row = next(line for line in out.splitlines() if line.startswith("attitude"))
    assert row.split()[2:5] == ["1", "1", "85.0"]  # subjects, sessions, mean
    code = main(["course", "report", str(done), str(cut_path), "--include-incomplete"])
    out, err = capsys.readouterr()
    row = next(line for line in out.splitlines() if line.startswith("attitude"))
    assert code == 0 and row.split()[2:5] == ["2", "2", "42.5"]
    assert "left out" not in err


@pytest.mark.parametrize("seconds", ["0", "-1", "3601"])
def test_an_input_wait_out_of_range_says_the_range_it_wants(tmp_path, capsys, seconds):
    """`--input-wait 0` said "must be 0 to 3600 s, got 0.0": a refusal of the value it
    named as allowed. Now it says more than 0, at most 3600, in one line, before anything
    opens."""
    course, cfg = _rig_without_paddles(tmp_path)
    code = main(["course", "--pilot", "live", "--config", str(cfg), "--course", str(course),
                 "--input-wait", seconds])
    _, err = capsys.readouterr()
    assert code == 2
    assert err.count("\n") == 1
    assert "--input-wait: must be more than 0 s, at most 3600" in err
    assert "must be 0 to" not in err
    assert not (tmp_path / "flights").exists()
