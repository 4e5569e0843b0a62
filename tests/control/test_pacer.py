"""The pacing of the person's outputs (flyer.control.pacer), on simulated time: what goes
out when, against the budget, for hands held still, moving, switching and gone."""

import itertools
import math

import pytest

from flyer.control.pacer import BURST, RateBound, Stream, hands_changed

RATE_HZ = 30.0


def fly(stream: Stream, arrivals: list[tuple[float, bool]], end_s: float) -> list[float]:
    """Run `stream` as the daemon does: at each arrival, and whenever it says it is due;
    returns the times of its outputs. `arrivals`: (time, changed), in order."""
    out: list[float] = []
    i, now_s = 0, 0.0
    while now_s < end_s:
        due_s = stream.due_s(now_s)
        next_arrival_s = arrivals[i][0] if i < len(arrivals) else math.inf
        if due_s <= now_s:
            out.append(now_s)
            stream.sent(now_s)
            continue
        if next_arrival_s <= due_s:
            now_s = next_arrival_s
            stream.arrive(now_s, arrivals[i][1])
            i += 1
        else:
            now_s = due_s
    return out


def test_the_bucket_bounds_every_window_to_the_rate_plus_its_burst() -> None:
    bound = RateBound(RATE_HZ)
    sent = []
    t = 0.0
    while t < 10.0:  # asks far above the rate: 1 kHz
        if bound.wait_s(t) == 0.0:
            bound.spend(t)
            sent.append(t)
        t += 0.001
    assert len(sent) <= RATE_HZ * 10.0 + BURST
    for start in [x * 0.5 for x in range(18)]:  # any 1 s window
        assert sum(1 for s in sent if start <= s < start + 1.0) <= RATE_HZ + BURST


def test_samples_at_the_rate_each_go_out_on_arrival() -> None:
    s = Stream(RATE_HZ, RATE_HZ)
    # 30 Hz with a millisecond of jitter either way, every sample a change
    arrivals = [(0.01 + k / 30.0 + (0.001 if k % 2 else -0.001), True) for k in range(300)]
    out = fly(s, arrivals, 10.5)
    waits = [min(o - a for o in out if o >= a) for a, _ in arrivals]
    assert max(waits) == 0.0  # none waited for a token or a tick
    last_s = arrivals[-1][0]
    between = [o for o in out if arrivals[0][0] <= o <= last_s]
    assert len(between) == len(arrivals)  # no keep-alive between them
    assert sum(1 for o in out if o < 10.0) <= RATE_HZ * 10.0 + 1


def test_a_change_after_holding_still_goes_out_at_once_at_50hz() -> None:
    # the rig's 50 Hz against 30 setpoints a second; the hands switch every 0.5 s
    s = Stream(RATE_HZ, RATE_HZ)
    arrivals = [(k * 0.02, k % 25 == 0) for k in range(500)]
    out = fly(s, arrivals, 10.5)
    changes = [a for a, changed in arrivals if changed]
    for a in changes:
        assert min(o - a for o in out if o >= a) == 0.0
    assert sum(1 for o in out if o < 10.0) <= RATE_HZ * 10.0 + BURST
    assert sum(1 for o in out if 2.0 <= o < 9.0) >= 7 * RATE_HZ - 2  # the stream stays full


def test_hands_moving_faster_than_the_budget_wait_only_for_their_token() -> None:
    s = Stream(RATE_HZ, RATE_HZ)
    arrivals = [(k * 0.02, True) for k in range(500)]  # every 50 Hz sample a change
    out = fly(s, arrivals, 10.5)
    waits = [min(o - a for o in out if o >= a) for a, _ in arrivals]
    assert max(waits) <= 1 / RATE_HZ + 1e-9  # at most one token's time, never a backlog
    assert sum(1 for o in out if o < 10.0) <= RATE_HZ * 10.0 + BURST


def test_with_nothing_arriving_the_keepalive_runs_at_the_rate() -> None:
    s = Stream(RATE_HZ, RATE_HZ)
    out = fly(s, [], 2.0)
    gaps = [b - a for a, b in itertools.pairwise(out)]
    assert gaps and all(g == pytest.approx(1 / RATE_HZ) for g in gaps)
    assert s.sent_on_arrival == 0


def test_the_stream_never_falls_below_what_the_autopilots_need() -> None:
    # hands gone mid-flight: the keep-alive carries on at the rate within two periods
    # (ArduCopter's GUID_TIMEOUT 3 s, PX4's 2 Hz offboard: far above both)
    s = Stream(RATE_HZ, RATE_HZ)
    arrivals = [(k * 0.02, k % 7 == 0) for k in range(100)]  # 2 s, then silence
    out = fly(s, arrivals, 5.0)
    gaps = [b - a for a, b in itertools.pairwise(out)]
    assert max(gaps) <= 2.0 / RATE_HZ + 1e-9
    assert all(g == pytest.approx(1 / RATE_HZ) for g in gaps[-50:])


def test_repeats_that_cannot_spare_a_token_are_skipped_not_queued() -> None:
    s = Stream(RATE_HZ, RATE_HZ)
    arrivals = [(k * 0.005, False) for k in range(2000)]  # 200 Hz of the same hands
    out = fly(s, arrivals, 10.5)
    assert s.repeats_skipped > 1000
    assert sum(1 for o in out if o < 10.0) <= RATE_HZ * 10.0 + BURST
    # what goes out is a sample that has just arrived, or the keep-alive
    on_arrival = set(a for a, _ in arrivals)
    assert sum(1 for o in out if o in on_arrival) > 0.9 * len(out)


def test_a_change_is_measured_from_the_hands_the_last_step_used() -> None:
    assert hands_changed(1.0, 2.0, None, 0.5)
    assert not hands_changed(1.4, 2.0, (1.0, 2.0), 0.5)
    assert hands_changed(1.0, 1.4, (1.0, 2.0), 0.5)
    # a slow hand: small moves add up against the last used sample
    used = (0.0, 0.0)
    moved = [hands_changed(0.2 * k, 0.0, used, 0.5) for k in range(1, 5)]
    assert moved == [False, False, True, True]
