"""The pure pieces: rolling statistics, TIMESYNC matching, sequence-gap loss, probe frames."""

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from flyer.latency.loss import LinkLoss, LossTracker, loss_pct
from flyer.latency.monitor import LinkLatency, RadioStatus
from flyer.latency.probe import MIN_SIZE, ProbeDecoder, encode_probe
from flyer.latency.stats import RollingStats
from flyer.latency.sweep import SweepStep
from flyer.latency.timesync import Timesync

# ------------------------------------------------------------------ rolling statistics

finite = st.floats(min_value=-1e6, max_value=1e6, allow_nan=False, allow_infinity=False)


@settings(max_examples=200, deadline=None)
@given(st.lists(finite, min_size=1, max_size=300), st.integers(min_value=1, max_value=50))
def test_rolling_stats_are_numpy_percentiles_of_the_last_window(values, window):
    stats = RollingStats(window)
    for v in values:
        stats.add(v)
    last = np.array(values[-window:])
    assert len(stats) == len(last)
    for q, got in ((50, stats.median), (95, stats.percentile(95)), (99, stats.percentile(99))):
        assert got == pytest.approx(float(np.percentile(last, q)), rel=1e-9, abs=1e-9)
    assert stats.max == last.max()


def test_rolling_stats_refuse_non_finite_and_summarise_in_ms():
    stats = RollingStats(10)
    assert stats.summary() is None
    assert math.isnan(stats.median)
    for v in (0.010, math.nan, 0.020, math.inf, 0.030, -math.inf):
        stats.add(v)
    assert stats.rejected == 3 and len(stats) == 3
    assert stats.summary(1e3) == {"median": 20.0, "p95": 29.0, "p99": 29.8, "max": 30.0}


def test_rolling_window_forgets_old_samples():
    stats = RollingStats(3)
    for v in (100.0, 1.0, 2.0, 3.0):
        stats.add(v)
    assert stats.max == 3.0 and stats.count == 4


# ------------------------------------------------------------------ TIMESYNC


def test_timesync_round_trip_and_offset():
    ts = Timesync()
    ts1 = ts.request(1_000_000_000)
    # the vehicle's clock reads 5 s at the middle of a 20 ms round trip
    sample = ts.answer(5_000_000_000, ts1, 1_020_000_000)
    assert sample is not None
    assert sample.rtt_s == pytest.approx(0.020)
    assert sample.offset_s == pytest.approx(5.0 - 1.010)
    assert ts.counters.answered == 1


def test_timesync_ignores_answers_that_are_not_ours():
    ts = Timesync()
    ts1 = ts.request(10)
    assert ts.answer(7, 999, 20) is None  # someone else's probe
    assert ts.answer(7, ts1, 20) is not None
    assert ts.answer(7, ts1, 30) is None  # the same answer twice
    assert ts.answer(0, ts1, 30) is None and ts.answer(-5, ts1, 30) is None
    c = ts.counters
    assert (c.answered, c.unmatched, c.rejected) == (1, 2, 2)


def test_timesync_counts_unanswered_probes_lost():
    ts = Timesync(timeout_s=1.0)
    late = ts.request(0)
    ts.request(500_000_000)
    assert ts.expire(1_200_000_000) == 1
    assert ts.pending == 1 and ts.counters.lost == 1
    assert ts.answer(3, late, 1_300_000_000) is None  # too late: not a measurement


def test_timesync_pending_is_bounded():
    ts = Timesync(max_pending=4)
    for i in range(10):
        ts.request(i + 1)
    assert ts.pending == 4 and ts.counters.lost == 6


# ------------------------------------------------------------------ sequence-gap loss


def _feed(seqs, resync_s=10.0):
    link = LinkLoss()
    for i, s in enumerate(seqs):
        link.observe(s, i * 0.01, resync_s)
    return link


def test_loss_counts_gaps_across_the_wrap():
    link = _feed([250, 251, 253, 254, 255, 1, 2])  # 252 and 0 missing
    assert (link.received, link.lost) == (7, 2)
    assert link.loss_pct == pytest.approx(100 * 2 / 9)  # MAVProxy: lost / (received + lost)


def test_loss_duplicates_are_not_counted_as_a_wrap():
    link = _feed([10, 11, 11, 12, 11])
    assert (link.received, link.lost, link.duplicates) == (3, 0, 2)


def test_loss_late_packet_is_taken_back():
    link = _feed([1, 2, 4, 5, 3])
    assert (link.received, link.lost, link.reordered) == (5, 0, 1)


def test_loss_restarts_after_silence():
    link = LinkLoss()
    link.observe(5, 0.0, 1.0)
    link.observe(200, 5.0, 1.0)  # a 5 s blackout: the count restarts, no 194 lost
    link.observe(201, 5.01, 1.0)
    assert (link.received, link.lost, link.resyncs) == (3, 0, 1)


def test_loss_on_a_slow_link_keeps_counting():
    link = LinkLoss()
    for t, seq in ((0.0, 1), (1.0, 2), (2.0, 3), (4.0, 5), (5.0, 6)):  # 1 Hz, 4 missing
        link.observe(seq, t, 1.0)
    assert (link.received, link.lost, link.resyncs) == (5, 1, 0)


@settings(max_examples=100, deadline=None)
@given(st.integers(0, 255), st.lists(st.booleans(), min_size=1, max_size=600))
def test_loss_equals_what_was_dropped(start, dropped):
    """A stream with some packets dropped (never 128 in a row): lost == dropped."""
    seqs = [(start + i) % 256 for i, d in enumerate(dropped) if not d]
    run = longest = 0
    for d in dropped:
        run = run + 1 if d else 0
        longest = max(longest, run)
    if not seqs or longest >= 128:
        return
    lead = next(i for i, d in enumerate(dropped) if not d)  # drops before the first are unseen
    tail = next(i for i, d in enumerate(reversed(dropped)) if not d)  # and after the last
    link = _feed(seqs)
    assert link.lost == sum(dropped) - lead - tail
    assert link.received == len(seqs)


def test_tracker_keeps_links_apart_and_is_bounded():
    t = LossTracker(max_links=2)
    for s in (0, 1, 3):
        t.observe(1, 1, s, 0.0)
    t.observe(51, 68, 7, 0.0)
    t.observe(9, 9, 0, 0.0)  # a third sender: not tracked
    assert t.totals(1) == (3, 1)
    assert t.loss_pct(1) == pytest.approx(25.0)
    assert t.untracked == 1
    assert loss_pct(0, 0) is None


def test_monitor_summary_has_the_summary_keys():
    m = LinkLatency(window=10, vehicle_sysid=1)
    s = m.summary()
    assert s["rtt_ms"] is None and s["command_age_ms"] is None
    assert s["loss_pct"] is None and s["radio"] is None
    ts1 = m.probe(1_000_000)
    m.on_timesync_answer(77, ts1, 3_000_000)
    m.on_command_written(1.000, 1.004)
    m.on_radio_status(RadioStatus(190, 180, 90, 40, 41, 2, 1, 0.0))
    s = m.summary()
    assert s["rtt_ms"]["median"] == pytest.approx(2.0)
    assert s["command_age_ms"]["max"] == pytest.approx(4.0)
    assert s["radio"]["remrssi"] == 180 and s["radio"]["txbuf"] == 90


# ------------------------------------------------------------------ probe frames


def test_probe_round_trip_and_size():
    frame = encode_probe(7, 123456, 987654321, 21)
    assert len(frame) == 21
    (p,) = ProbeDecoder().feed(frame)
    assert (p.tag, p.seq, p.sent_ns, p.size) == (7, 123456, 987654321, 21)
    with pytest.raises(ValueError):
        encode_probe(0, 0, 0, MIN_SIZE - 1)


@settings(max_examples=100, deadline=None)
@given(
    st.lists(st.integers(0, 2**32 - 1), min_size=1, max_size=20),
    st.binary(max_size=40),
    st.integers(1, 30),
)
def test_probe_stream_survives_junk_and_any_split(seqs, junk, chunk):
    stream = b"".join(junk + encode_probe(1, s, s * 3, 24) for s in seqs)
    d = ProbeDecoder()
    got = []
    for i in range(0, len(stream), chunk):
        got += d.feed(stream[i : i + chunk])
    assert [p.seq for p in got] == seqs


def test_probe_corrupted_frame_is_counted_not_decoded():
    frame = bytearray(encode_probe(1, 5, 10, 21))
    frame[10] ^= 0xFF
    d = ProbeDecoder()
    assert d.feed(bytes(frame) + encode_probe(1, 6, 12, 21))[0].seq == 6
    assert d.bad_frames == 1


def test_sweep_step_counts_loss_duplicates_reorders_and_corruption():
    ms = 1_000_000
    step = SweepStep(10.0, 5, 21)
    for seq in range(5):
        step.on_sent(seq, seq * ms)
    assert step.on_echo(0, 0, 5 * ms) == "ok"  # 5 ms
    assert step.on_echo(2, 2 * ms, 9 * ms) == "ok"  # 7 ms
    assert step.on_echo(1, 1 * ms, 9 * ms + ms // 2) == "ok"  # after 2: reordered, 8.5 ms
    assert step.on_echo(1, 1 * ms, 10 * ms) == "duplicate"
    assert step.on_echo(3, 1234, 10 * ms) == "corrupt"  # its timestamp was changed
    assert step.on_echo(42, 0, 10 * ms) == "corrupt"  # never sent
    r = step.result()
    assert (r["sent"], r["received"], r["reordered"], r["duplicated"], r["corrupt"]) == (
        5, 3, 1, 1, 2)
    assert r["loss_pct"] == 40.0
    assert r["rtt_ms"]["median"] == pytest.approx(7.0)
    assert r["rtt_ms"]["max"] == pytest.approx(8.5)


def test_the_summary_names_the_clock_offset_for_what_it_is():
    """TIMESYNC's offset is the vehicle's boot clock minus flyer's monotonic one: large
    even with the simulator in the process (issue 24: `clock_offset_ms: -281220` read as
    an error). Its key says which clocks."""
    from flyer.latency.monitor import LinkLatency

    link = LinkLatency()
    ts1 = link.probe(300_000_000_000)  # this machine up 300 s
    # the vehicle booted 281.22 s after it: its clock reads 18.7805 s mid-exchange
    link.on_timesync_answer(18_780_500_000, ts1, 300_001_000_000)
    latency = link.summary()["latency"]
    assert "clock_offset_ms" not in latency
    assert latency["vehicle_boot_clock_offset_ms"] == pytest.approx(-281_220.0, abs=0.01)
