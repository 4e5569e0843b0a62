"""A vehicle that says nonsense (issue 12, "Must show", first bullet).

`flyer run` as a user runs it, against a hostile MAVLink peer on loopback (system 1,
tests/safety/hostile_peer.py): first an ArduCopter flying in GUIDED, then, while it keeps
flying, more than 10,000 messages of junk: every dialect message with random fields, NaN,
+-inf and +-1e38 in ATTITUDE / LOCAL_POSITION_NED / VFR_HUD, GLOBAL_POSITION_INT of random
32-bit values, and packets from systems 2, 51 and 255. Then SIGTERM.

What a person would notice is asserted: every setpoint and gimbal angle the vehicle got is
finite and within the config's limits; the summary's and the status line's altitudes are
ones the vehicle really flew; no fence failsafe while the vehicle was 100 m from home; every
implausible message counted in `telemetry_rejected`, every foreign packet in
`link.foreign_packets`; the link loss is what was lost (nothing, on loopback); after
SIGTERM, exit 0 by itself with the zero-velocity setpoints last.
"""

from __future__ import annotations

import json
import math
import os
import signal
import subprocess
import sys
import time
from collections import Counter
from pathlib import Path

import pytest
import yaml
from hostile_peer import (
    GATED,
    MAY_REJECT,
    MUST_REJECT,
    HostilePeer,
    make_junk,
    udp_socket_queue,
)

from flyer.daemon import STOP_SETPOINTS

ROOT = Path(__file__).resolve().parents[2]
SIM_YAML = ROOT / "configs" / "sim.yaml"
BEHAVE_S = 2.0  # steering on good telemetry before the junk
AFTER_S = 1.0  # and after it, before SIGTERM

pytestmark = pytest.mark.skipif(
    not Path("/proc/net/udp").exists(), reason="flow control reads flyer's socket queue there"
)


def _config(tmp_path: Path, port: int) -> tuple[Path, dict]:
    data = yaml.safe_load(SIM_YAML.read_text())
    data["vehicle"]["link"] = f"udpout:127.0.0.1:{port}"
    data["vehicle"]["auto_takeoff"]["enabled"] = False  # the peer is already flying
    data["vehicle"]["params"] = {}  # it knows no parameters: flyer flies the config's limits
    data["feedback"]["gimbal"]["enabled"] = True
    data["records"]["root"] = str(tmp_path / "flights")
    data["logging"]["status_interval_s"] = 0.5
    path = tmp_path / "hostile.yaml"
    path.write_text(yaml.safe_dump(data))
    return path, data


def _flyer(*args: str, **kw) -> subprocess.Popen:
    env = {**os.environ, "PYTHONPATH": str(ROOT)}
    return subprocess.Popen([sys.executable, "-m", "flyer", *args], env=env, cwd=ROOT, **kw)


def _wait(pred, timeout_s: float, what: str, proc: subprocess.Popen, log: Path) -> None:
    end = time.monotonic() + timeout_s
    while not pred():
        if proc.poll() is not None:
            raise AssertionError(f"flyer exited ({proc.returncode}) before {what}:\n"
                                 + log.read_text()[-3000:])  # fmt: skip
        if time.monotonic() > end:
            proc.kill()
            raise AssertionError(f"{what} not within {timeout_s} s:\n" + log.read_text()[-3000:])
        time.sleep(0.02)


def _moving(r) -> bool:
    m = r.msg
    return math.hypot(m.vx, m.vy) > 1.0


def test_hostile_vehicle_cannot_make_flyer_send_nonsense(tmp_path):
    max_range_m = yaml.safe_load(SIM_YAML.read_text())["vehicle"]["max_range_m"]
    junk = make_junk(12, dialect_rounds=4, evil=4500, random_gpi=3000, foreign=2700,
                     max_range_m=max_range_m)  # fmt: skip
    assert len(junk) >= 10_000
    peer = HostilePeer(junk)
    cfg_path, cfg = _config(tmp_path, peer.port)
    check = subprocess.run([sys.executable, "-m", "flyer", "check-config", str(cfg_path)],
                           env={**os.environ, "PYTHONPATH": str(ROOT)}, cwd=ROOT,
                           capture_output=True, text=True, timeout=30)  # fmt: skip
    assert check.returncode == 0 and "OK" in check.stdout, check.stdout + check.stderr

    summary_path = tmp_path / "summary.json"
    log_path = tmp_path / "flyer.log"
    peer.start()
    with log_path.open("w") as log:
        proc = _flyer("run", "--config", str(cfg_path), "--summary", str(summary_path),
                      "--json-logs", stdout=log, stderr=log)  # fmt: skip
    try:
        _wait(lambda: any(_moving(r) for r in peer.setpoints()), 20, "steering", proc, log_path)
        time.sleep(BEHAVE_S)
        peer.start_junk()
        _wait(peer.junk_done.is_set, 30, "the junk sent", proc, log_path)

        def drained() -> bool:
            q = peer.flyer_queue()
            return q is None or q[0] < 16_384

        _wait(drained, 10, "flyer's socket drained", proc, log_path)
        time.sleep(AFTER_S)
        queue = peer.flyer_queue()
        t0 = time.monotonic()
        proc.send_signal(signal.SIGTERM)
        try:  # a hang guard only: how soon it exits is a figure (printed), not a verdict
            proc.wait(timeout=60)
        except subprocess.TimeoutExpired:
            raise AssertionError("flyer did not exit within 60 s of SIGTERM:\n"
                                 + log_path.read_text()[-3000:]) from None
        exit_s = time.monotonic() - t0
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait()
        peer.stop()
    assert peer.error is None, repr(peer.error)
    text = log_path.read_text()
    events = [json.loads(ln) for ln in text.splitlines() if ln.startswith("{")]
    st = peer.stats
    print(f"\nexit after SIGTERM: {exit_s * 1000:.0f} ms; junk sent {sum(st.sent.values())} "
          f"({dict(st.sent)}) in {st.junk_s:.1f} s, good telemetry {st.good_sent}, "
          f"flyer's queue max {st.max_flyer_queue_bytes} B, flow waits {st.flow_waits}")

    # --- the process: exit 0, no traceback, no handler failure, gone soon after SIGTERM
    assert proc.returncode == 0, text[-3000:]
    assert "Traceback" not in text, text[-3000:]
    failed = [e for e in events if e.get("event") == "message handler failed"]
    assert not failed, failed[:3]
    # it ended by itself through the stop's path: the zero-velocity setpoints last (what the
    # vehicle got), the summary written, the last log lines its "stopped" and the closing
    # summary line (a JSON line too with --json-logs)
    assert [e.get("event") for e in events[-2:]] == ["stopped", "flight summary"], events[-3:]
    last = [r.msg for r in peer.setpoints()[-STOP_SETPOINTS:]]
    assert len(last) == STOP_SETPOINTS
    assert all(m.vx == m.vy == m.vz == m.yaw_rate == 0.0 for m in last), last
    # Over loopback nothing is lost: the peer kept flyer's socket queue short.
    assert queue is not None and queue[1] == 0, f"flyer's socket dropped {queue} datagrams"
    summary = json.loads(summary_path.read_text())

    # --- what the vehicle received: every setpoint finite and within the limits
    safety = cfg["safety"]
    setpoints = peer.setpoints()
    junk_setpoints = [r for r in setpoints if r.phase == "junk"]
    assert len(junk_setpoints) > 30, "flyer stopped sending setpoints under the junk"
    assert any(_moving(r) for r in junk_setpoints), "flyer stopped steering under the junk"
    eps = 1e-4  # float32 on the wire
    for r in setpoints:
        m = r.msg
        values = (m.vx, m.vy, m.vz, m.yaw_rate, m.x, m.y, m.z, m.afx, m.afy, m.afz, m.yaw)
        assert all(math.isfinite(v) for v in values), m
        assert (m.type_mask, m.coordinate_frame, m.target_system) == (1479, 8, 1), m
        assert math.hypot(m.vx, m.vy) <= safety["max_speed_mps"] + eps, m
        assert -m.vz <= safety["max_climb_mps"] + eps, m  # NED: up is negative
        assert m.vz <= safety["max_descent_mps"] + eps, m
        assert abs(m.yaw_rate) <= math.radians(safety["max_yaw_rate_dps"]) + eps, m

    # --- the gimbal: finite, within its range
    g = cfg["feedback"]["gimbal"]
    gimbal = peer.gimbal()
    assert len([r for r in gimbal if r.phase == "junk"]) > 30
    for r in gimbal:
        pitch, yaw = math.degrees(r.msg.pitch), math.degrees(r.msg.yaw)
        assert math.isfinite(pitch) and math.isfinite(yaw), r.msg
        assert g["pitch_min_deg"] - eps <= pitch <= g["pitch_max_deg"] + eps, r.msg
        assert abs(yaw) <= g["yaw_limit_deg"] + eps, r.msg

    # --- altitudes: the summary's and the status line's are ones the vehicle flew
    # (every junk altitude is beyond reach or kilometres from it: none may count)
    lo, hi = min(st.good_alt_m) - 0.06, max(st.good_alt_m) + 0.06  # the status rounds to 0.1
    for key in ("min_altitude_m", "max_altitude_m"):
        alt = summary[key]
        assert alt is None or abs(alt) <= max_range_m, (key, alt)
        assert alt is None or lo <= alt <= hi, (key, alt, lo, hi)
    status_alts = [e["alt_m"] for e in events if e.get("event") == "status" and e.get("alt_m")]
    assert status_alts, "no status line with an altitude"
    assert all(lo <= a <= hi for a in status_alts), (min(status_alts), max(status_alts))

    # --- the fence: the vehicle circled 20-100 m from home (fence 300 m), so any fence
    # failsafe is a false one, and 70 ms on/off episodes are the defect of issue 12
    print("failsafes:", summary["failsafes"])
    fence = [f for f in summary["failsafes"] if f["kind"] == "geofence"]
    assert not fence, f"{len(fence)} geofence episodes, e.g. {fence[:5]}"

    # --- telemetry_rejected: what was sent of each implausible kind, counted
    rejected = summary["telemetry_rejected"]
    must, may, must_nf, may_nf = Counter(), Counter(), Counter(), Counter()
    for j in junk:
        # the autopilot's own: another component's telemetry is not the vehicle's state,
        # dropped before the gates (link.other_component_packets)
        if (j.sysid, j.compid) == (1, 1) and j.verdict in (MUST_REJECT, MAY_REJECT):
            kind = j.msg.get_type()
            (must if j.verdict == MUST_REJECT else may)[kind] += 1
            if j.non_finite:
                (must_nf if j.verdict == MUST_REJECT else may_nf)[kind] += 1
    print("telemetry_rejected:", rejected)
    print("expected (must + may):", {k: (must[k], may[k]) for k in GATED})
    for kind in GATED:
        got = sum(rejected.get(kind, {}).values())
        assert must[kind] <= got <= must[kind] + may[kind], (kind, got, must[kind], may[kind])
        nf = rejected.get(kind, {}).get("non_finite", 0)
        assert must_nf[kind] <= nf <= must_nf[kind] + may_nf[kind], (kind, nf, must_nf[kind])
    for kind in ("ATTITUDE", "LOCAL_POSITION_NED", "VFR_HUD", "GLOBAL_POSITION_INT"):
        assert must[kind] > 300, (kind, must[kind])  # the crafted ones are there in bulk

    # --- foreign systems: ignored and counted, the radio's RADIO_STATUS kept apart
    by_sys = st.sent_by_system
    foreign = by_sys[2] + by_sys[255] + by_sys[51] - st.radio_status_from_51
    assert summary["link"]["foreign_packets"] == foreign, (summary["link"], foreign)
    assert summary["link"]["bad_packets"] == 0  # every junk packet had a valid CRC
    others = sum(1 for j in junk if j.sysid == 1 and j.compid != 1)
    assert summary["link"]["other_component_packets"] >= others, (summary["link"], others)

    # --- loss: the vehicle's own component numbered every packet it sent in one sequence
    # (junk and good alike) and loopback lost none; other systems' and components' junk
    # numbers are their own and must not count
    links = summary["latency"]["links"] if "latency" in summary else summary.get("links", {})
    print("loss_pct:", summary["loss_pct"], "vehicle link:", links.get("1:1"),
          "vehicle packets sent:", st.vehicle_packets)  # fmt: skip
    vehicle_links = sorted(k for k in links if k.startswith("1:"))
    assert vehicle_links == ["1:1"], vehicle_links  # a gimbal's or a camera's numbers are theirs
    defects = []  # the last two checks: both reported together
    if summary["loss_pct"] != 0.0:
        defects.append(
            f"loss_pct {summary['loss_pct']} with nothing lost: vehicle link {links.get('1:1')}; "
            f"it sent {st.vehicle_packets} packets numbered in one sequence, so the gaps are "
            "the packets the plausibility gate rejected (their numbers were skipped)"
        )

    # --- the log: rejections "logged once per episode", which a person must be able to
    # read: with junk among good messages for seconds, an episode is those seconds, not
    # each run of junk between two good messages. Bound: two lines per gated kind per
    # second of junk (a once-a-second reminder with a count would pass).
    lines = [e for e in events if e.get("event") == "vehicle telemetry rejected"]
    again = [e for e in events if e.get("event") == "vehicle telemetry plausible again"]
    bound = 2 * len(GATED) * (st.junk_s + AFTER_S + 1)
    print(f"log: {len(lines)} 'rejected' and {len(again)} 'plausible again' lines for "
          f"{sum(sum(r.values()) for r in rejected.values())} rejections in {st.junk_s:.1f} s")
    if len(lines) > bound:
        defects.append(f"{len(lines)} 'vehicle telemetry rejected' warnings and {len(again)} "
                       f"'plausible again' in {st.junk_s:.1f} s of junk (bound {bound:.0f}): "
                       "a new episode per run of junk between two good messages")
    assert not defects, "\n".join(defects)


def test_udp_socket_queue_reads_a_socket_of_this_process():
    import socket

    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as rx, \
            socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as tx:  # fmt: skip
        rx.bind(("127.0.0.1", 0))
        port = rx.getsockname()[1]
        assert udp_socket_queue(port) == (0, 0)
        tx.sendto(b"x" * 100, ("127.0.0.1", port))
        time.sleep(0.05)
        queued, drops = udp_socket_queue(port)
        assert queued >= 100 and drops == 0
