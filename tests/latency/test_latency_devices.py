"""The XBee models, the paper's far end and its accounting: pure, on the models' clocks."""

import math
import statistics

import pytest

from flyer.latency.devices import DEVICES, device_params, parse_devices
from flyer.latency.farend import FeedbackFarEnd
from flyer.latency.pair import AIR, GROUND
from flyer.latency.probe import ProbeDecoder, encode_feedback, encode_probe
from flyer.latency.radio import make_pair
from flyer.latency.sweep import SweepStep
from flyer.latency.xbee import CsmaRadioPair, xbee_pro, xbee_wifi


def test_xbee_timings_are_the_datasheets():
    p = xbee_pro()
    assert p.byte_s == pytest.approx(32e-6)  # 250 kbit/s
    assert p.slot_s == pytest.approx(320e-6) and p.cca_s == pytest.approx(128e-6)
    assert p.air_time_s(21) == pytest.approx((21 + 17) * 32e-6)
    assert p.ro_s == pytest.approx(3 * 10 / 57600)  # RO 3 character times
    w = xbee_wifi()
    assert w.cca_s == pytest.approx(28e-6)  # DIFS, 802.11g
    # 21 + 64 bytes at 54 Mbit/s: 16 + 680 + 6 bits -> 4 symbols of 4 us, plus 26 us
    assert w.air_time_s(21) == pytest.approx(26e-6 + 4 * 4e-6)
    assert math.isinf(w.ground_baud)


def _one_way(pair, end, size, rate_hz, seconds, start=0.0):
    out, n = [], int(seconds * rate_hz)
    for i in range(n):
        t = start + i / rate_hz
        out += pair.advance(t)
        pair.offer(end, i.to_bytes(4, "little") + bytes(size - 4), t)
    out += pair.advance(start + n / rate_hz + 5)
    return out


def test_xbee_pro_lone_frame_takes_serial_ro_access_air_and_serial():
    p = xbee_pro()
    pair = CsmaRadioPair(p, 0.0)
    out = _one_way(pair, GROUND, 21, 5, 200)  # 1000 lone frames
    lat = [d.t_s - d.offered_t_s for d in out]
    serial_s = 21 * 10 / p.baud
    backoff_s = (2**p.min_be - 1) / 2 * p.slot_s
    expected = 2 * serial_s + p.ro_s + backoff_s + p.cca_s + p.turnaround_s + p.air_time_s(21)
    assert statistics.fmean(lat) == pytest.approx(expected, rel=0.05)
    assert len(out) == 1000 and pair.stats[GROUND].retries == 0


def test_both_xbees_at_once_collide_and_retry_never_reorder():
    pair = CsmaRadioPair(xbee_pro(seed=5), 0.0)
    up, down = [], []
    for i in range(2000):  # both ends write at the same instants, 50 Hz
        t = i / 50
        for d in pair.advance(t):
            (up if d.end == AIR else down).append(d)
        pair.offer(GROUND, i.to_bytes(4, "little") + bytes(52), t)
        pair.offer(AIR, i.to_bytes(4, "little") + bytes(52), t)
    for d in pair.advance(100):
        (up if d.end == AIR else down).append(d)
    retries = pair.stats[GROUND].retries + pair.stats[AIR].retries
    assert retries > 0  # same instants, same serial time: they meet on the air
    for got in (up, down):
        seqs = [int.from_bytes(d.data[:4], "little") for d in got]
        assert seqs == sorted(seqs)
        assert len(got) >= 0.99 * 2000  # three retries get almost all through


def test_xbee_serial_line_is_the_limit_at_9600_baud():
    pair = CsmaRadioPair(xbee_pro(baud=9600), 0.0)
    out = _one_way(pair, AIR, 56, 30, 20)  # 1680 B/s offered to a 960 B/s line
    st = pair.stats[AIR]
    assert st.host_dropped > 0 and len(out) < 0.7 * st.offered


def test_transparent_mode_cuts_the_stream_at_100_bytes():
    pair = CsmaRadioPair(xbee_pro(), 0.0)
    out = _one_way(pair, GROUND, 150, 2, 10)  # frames larger than a packet
    assert len(out) == 20 and all(len(d.data) == 150 for d in out)
    assert pair.stats[GROUND].air_packets >= 40


def test_feedback_far_end_answers_at_the_command_rate_with_the_newest_command():
    fe = FeedbackFarEnd()
    assert fe.on_frame(encode_probe(3, 0, 1000, 21, 20.0, 56), 0.0) == []
    assert fe.next_tick_s() == pytest.approx(0.025)  # half a period on
    assert fe.on_frame(encode_probe(3, 1, 2000, 21, 20.0, 56), 0.01) == []
    (frame,) = fe.tick(0.025)
    (p,) = ProbeDecoder().feed(frame)
    assert p.feedback and p.step_tag == 3 and len(frame) == 56
    assert (p.seq, p.sent_ns, p.fb_seq, p.commands_seen) == (1, 2000, 0, 2)
    assert p.hold_us == 15_000  # it waited from 0.01 to 0.025
    assert fe.next_tick_s() == pytest.approx(0.025 + 0.05 * (1 - 0.05 / 10))
    assert fe.tick(0.03) == []  # not due
    # no command for a second: it stops
    assert fe.next_tick_s() < 1.1 and fe.tick(fe.next_tick_s())
    while math.isfinite(fe.next_tick_s()):
        fe.tick(fe.next_tick_s())
    assert fe._next_s > 1.0
    # a command that does not ask for feedback is echoed as it came
    echo = encode_probe(4, 7, 3000, 21)
    assert fe.on_frame(echo, 2.0) == [echo]


def test_feedback_phase_sweeps_the_period():
    fe = FeedbackFarEnd()
    holds, t = [], 0.0
    for seq in range(200):  # 10 s of 20 Hz commands
        t = seq / 20
        while fe.next_tick_s() <= t:
            for frame in fe.tick(fe.next_tick_s()):
                holds.append(ProbeDecoder().feed(frame)[0].hold_us / 1e3)
        fe.on_frame(encode_probe(1, seq, seq, 21, 20.0, 56), t)
    assert min(holds) < 5 and max(holds) > 45  # every phase of the 50 ms period
    assert statistics.fmean(holds) == pytest.approx(25, abs=5)


def test_a_late_feedback_tick_holds_its_command_longer_but_never_beyond_the_previous_tick():
    """On a real clock a busy machine runs a feedback tick late: the command it carries
    waited that much longer (what `hold_us` says, so that the link's own round trip is
    the rest), yet always less than the gap since the previous tick: each command goes
    back on the first tick after it came."""
    fe = FeedbackFarEnd()
    fe.on_frame(encode_probe(1, 0, 0, 21, 50.0, 56), 0.0)
    ticks, firsts, carried, seq = [], [], set(), 1
    for late_s in (0.0, 0.012, 0.0, 0.031, 0.004, 0.07, 0.0, 0.0):  # each tick's lateness
        t_tick = fe.next_tick_s() + late_s
        for frame in fe.tick(t_tick):
            p = ProbeDecoder().feed(frame)[0]
            if p.seq not in carried:  # the first feedback to carry it: the one measured
                carried.add(p.seq)
                firsts.append((p.hold_us / 1e6, t_tick, ticks[-1] if ticks else None))
        ticks.append(t_tick)
        fe.on_frame(encode_probe(1, seq, seq, 21, 50.0, 56), t_tick + 0.001)  # just after
        seq += 1
    holds = [h for h, _, _ in firsts]
    assert len(firsts) == 8 and max(holds) > 0.02 * 1.5  # late ticks: longer than a period
    for hold, t_tick, before in firsts:
        assert before is None or hold < t_tick - before, (hold, t_tick, before)


def test_feedback_accounting_counts_each_way():
    ms = 1_000_000
    step = SweepStep(10.0, 10, 21, reply_size=56, steady_from_seq=2)
    for seq in range(12):
        step.on_sent(seq, seq * 100 * ms)
    # the far end missed command 5; feedback 3 and 7 never came
    seen = 0
    fb = 0
    for seq in range(12):
        if seq == 5:
            continue
        seen += 1
        if fb not in (3, 7):
            t_rx = seq * 100 * ms + 40 * ms
            assert step.on_feedback(fb, seq, seq * 100 * ms, seen, t_rx, 10_000) == "ok"
        fb += 1
    assert step.on_feedback(2, 2, 200 * ms, 3, 300 * ms) == "duplicate"
    assert step.on_feedback(20, 4, 1234, 5, 500 * ms) == "corrupt"
    r = step.result()
    assert r["uplink"]["lost"] == 1  # command 5
    assert r["downlink"]["lost"] == 2 and r["downlink"]["sent"] == 10
    assert r["rtt_ms"]["median"] == pytest.approx(40.0)
    assert r["link_rtt_ms"]["median"] == pytest.approx(30.0)
    assert r["uplink"]["sent"] == 10  # commands 2..11, counted from the one before
    assert r["loss_pct"] == pytest.approx(100 * 3 / 20)
    assert step.complete


def test_encode_feedback_refuses_a_frame_too_small():
    with pytest.raises(ValueError):
        encode_feedback(1, 0, 0, 0, 0, 20)


@pytest.mark.parametrize("name", list(DEVICES))
def test_each_device_carries_the_papers_protocol_at_30_hz_without_loss(name):
    params, unused = device_params(name, {"baud": 57600, "max_window_ms": 33})
    assert unused == ([] if name.startswith("sik") else ["max_window_ms"])
    fe = FeedbackFarEnd()
    pair = make_pair(params, 0.0, far_end=fe)
    got = 0
    for i in range(300):  # 10 s
        t = i / 30
        got += sum(d.end == GROUND for d in pair.advance(t))
        pair.offer(GROUND, encode_probe(1, i, round(t * 1e9), 21, 30.0, 56), t)
    got += sum(d.end == GROUND for d in pair.advance(15))
    assert fe.seen == 300 and got == fe.feedback_sent


def test_device_names_are_checked():
    assert parse_devices("sik, xbee-wifi") == ["sik", "xbee-wifi"]
    for bad in ("", "sik,sik", "lora"):
        with pytest.raises(ValueError):
            parse_devices(bad)
