"""When a step runs: on its input's arrival, within a rate budget (pure; no clock read).

The person's latency comes first (design.md section 7, style.md habit 16): a paddle
sample runs the control step that uses it when it arrives, a vehicle packet the platform
frame, a head sample the gimbal command. A rate is a bound on how often bytes leave, not
a clock that inputs wait for:

- `RateBound` is a token bucket: `rate_hz` tokens a second, at most `burst` kept. Each
  output spends one; an output that finds less than it needs waits until the bucket has
  earned it (never a fixed tick: only the deficit).
- `Stream` is one output (the setpoints, the platform's frames, the gimbal's commands):
  arrivals mark it pending; `due_s` says when it should go (at once, when its token is
  earned, or at its keep-alive deadline when nothing arrives); `sent` spends the token.

The setpoint stream's policy (docs/architecture.md): a sample that *changes* the hands
(by more than `inputs.paddles.change_deg` from the last sample a step used) goes out as
soon as a token is there; a sample that *repeats* them goes out at its arrival only while
the bucket keeps `reserve` tokens beyond it, else not at all (the next sample carries
newer hands), so a change always finds a token waiting: the burst is earned while the
hands hold still, and what goes out is always a sample that has just arrived. With
nothing arriving, a keep-alive deadline
`period_s` after the last output still runs the step (hands level when the paddles are
gone, the failsafes' timing, holds). While inputs keep arriving the keep-alive waits
`SLACK` periods longer, so it does not fire just before a sample that is a little late
and take its token. Over any window, outputs <= rate_hz * window + burst.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

BURST = 3.0  # tokens: one change and two repeats' jitter; 3 setpoints is 0.1 s of 30 Hz
RESERVE = 1.0  # tokens a repeat leaves for the next change of the hands
# periods the keep-alive waits past one while inputs keep arriving: a sample a little
# late then goes itself instead of a keep-alive with the one before; and at 50 Hz against
# 30, a repeat skipped for want of a spare token is followed by the next sample, not by a
# keep-alive of the old one (0.25 measured a p99 of 10.9 ms at 30 Hz paddles)
SLACK = 1.0
LIVE_PERIODS = 2.0  # an input within this many periods counts as arriving


@dataclass(slots=True)
class RateBound:
    """A token bucket: `rate_hz` on average, bursts of at most `burst`."""

    rate_hz: float
    burst: float = BURST
    tokens: float = math.nan  # NaN: full at the first use
    t_s: float = math.nan  # when `tokens` was last brought up to date

    def level(self, now_s: float) -> float:
        """Tokens at `now_s` (not spent)."""
        if math.isnan(self.tokens):
            return self.burst
        return min(self.burst, self.tokens + max(0.0, now_s - self.t_s) * self.rate_hz)

    def wait_s(self, now_s: float, need: float = 1.0) -> float:
        """Seconds from `now_s` until the bucket holds `need` tokens (0: it does)."""
        short = need - self.level(now_s)
        return 0.0 if short <= 0.0 else short / self.rate_hz

    def spend(self, now_s: float) -> None:
        """One output left at `now_s` (may go below zero: the next ones wait longer)."""
        self.tokens = self.level(now_s) - 1.0
        self.t_s = now_s


@dataclass(slots=True)
class Stream:
    """One paced output: pending arrivals, its bucket, its keep-alive."""

    rate_hz: float  # the budget, outputs a second
    keepalive_hz: float  # an output at least this often when nothing arrives
    reserve: float = RESERVE  # tokens a repeat must leave (0: every arrival is a change)
    bucket: RateBound = field(init=False)
    last_s: float = -math.inf  # the last output
    arrived_s: float = -math.inf  # the last arrival
    pending: bool = False  # an arrival not yet sent
    changed: bool = False  # ... and it changes what goes out
    sent_on_arrival: int = 0  # counters for the summary
    sent_on_deadline: int = 0
    repeats_skipped: int = 0

    def __post_init__(self) -> None:
        self.bucket = RateBound(self.rate_hz)

    @property
    def period_s(self) -> float:
        return 1.0 / self.keepalive_hz

    def arrive(self, now_s: float, changed: bool = True) -> None:
        self.arrived_s = now_s
        if not (changed or self.pending) and self.bucket.level(now_s) < 1.0 + self.reserve:
            self.repeats_skipped += 1  # no token to spare for a repeat: not worth a wait
            return
        self.pending = True
        self.changed = self.changed or changed

    def deadline_s(self) -> float:
        """The keep-alive: one period after the last output, a little more while inputs
        arrive at about the rate (a late one then takes its own token)."""
        live = self.arrived_s > self.last_s - LIVE_PERIODS * self.period_s
        return self.last_s + self.period_s * (1.0 + SLACK if live else 1.0)

    def due_s(self, now_s: float) -> float:
        """When the next output should go: now or later, never before its token."""
        when = self.deadline_s()
        if self.pending:  # a change waits for its token; a repeat was let in with one
            when = min(when, now_s + self.bucket.wait_s(now_s))
        # the keep-alive spends a token too: it waits for one as well
        return max(when, now_s + self.bucket.wait_s(now_s))

    def sent(self, now_s: float) -> None:
        if self.pending:
            self.sent_on_arrival += 1
        else:
            self.sent_on_deadline += 1
        self.bucket.spend(now_s)
        self.last_s = now_s
        self.pending = self.changed = False

    def stats(self) -> dict[str, int]:
        return {"on_arrival": self.sent_on_arrival, "on_deadline": self.sent_on_deadline,
                "repeats_skipped": self.repeats_skipped}  # fmt: skip


def hands_changed(left_deg: float, right_deg: float, used: tuple[float, float] | None,
                  change_deg: float) -> bool:  # fmt: skip
    """Whether a sample moves the hands by more than `change_deg` from the sample the
    last step used (`used`: None, no step used one yet)."""
    if used is None:
        return True
    return abs(left_deg - used[0]) > change_deg or abs(right_deg - used[1]) > change_deg
