"""One frequency of `flyer latency-test`: what was sent, what came back, and how.

Pure bookkeeping: the caller passes the send and receive times (ns, monotonic). The
round trip is measured against our own record of when each sequence number left, so a
reply whose timestamp was altered on the way is counted as corrupt, not believed.

Two protocols (flyer.latency.probe):

- **feedback** (the paper's): the far end sends feedback at the command rate, each
  carrying the newest command it has seen. A command's round trip is its emission to
  the first feedback that carries it; a command overtaken by a newer one before any
  feedback left is not measured (the paper's protocol cannot see it either). Loss
  counts both ways: of the steady commands sent, those the far end did not report
  seeing by the end (from its `commands_seen` against the command numbers it reports;
  one sent after the newest it reported is lost, still queued, or its report did not
  come back in time: `unreported`), and feedback that never came (gaps in `fb_seq`
  between the first and the newest that came: how many the far end sent after that,
  the ground cannot know). With no steady feedback at all neither direction is known:
  no loss figure, not 100 %.
- **echo**: the far end sends each command back; its round trip and loss are direct.

Only the steady state counts: commands from `steady_from_seq` on (the warm-up before
it fills the radio's buffers to where they settle) and the feedback from the first one
that reports such a command.
"""

from __future__ import annotations

import statistics
from typing import Any

from flyer.latency.loss import loss_pct
from flyer.latency.stats import RollingStats

MAX_SAMPLES = 1_000_000


class SweepStep:
    """Commands sent at `rate_hz` and what came back."""

    def __init__(
        self, rate_hz: float, count: int, size: int, reply_size: int = 0,
        steady_from_seq: int = 0,
    ) -> None:  # fmt: skip
        self.rate_hz = rate_hz
        self.count = count  # commands in the steady state
        self.size = size
        self.reply_size = reply_size
        self.steady_from_seq = steady_from_seq
        self._sent_ns: dict[int, int] = {}
        self._back: set[int] = set()  # echo: commands back; feedback: commands measured
        self._highest = -1
        window = max(1, min(MAX_SAMPLES, count))
        self.rtt = RollingStats(window)  # seconds
        self.link_rtt = RollingStats(window)  # less the wait at the far end (feedback)
        self.hold = RollingStats(window)  # the wait at the far end for a feedback tick
        self._rtt_by_seq: list[tuple[int, float]] = []
        self.duplicated = 0
        self.reordered = 0
        self.corrupt = 0  # a reply of nothing we sent, or with another timestamp
        self.first_sent_ns: int | None = None
        self.last_sent_ns: int | None = None
        # feedback
        self._fb_seen: set[int] = set()
        self._fb_highest = -1
        # (fb_seq, cmd_seq, seen) of the first steady feedback; (cmd_seq, seen) of the newest
        self._first: tuple[int, int, int] | None = None
        self._last: tuple[int, int] | None = None
        self.newest_reported = -1

    @property
    def feedback(self) -> bool:
        return self.reply_size > 0

    @property
    def sent(self) -> int:
        """Commands sent in the steady state."""
        return sum(1 for s in self._sent_ns if s >= self.steady_from_seq)

    @property
    def received(self) -> int:
        """Echo: commands back in the steady state; feedback: steady feedback frames."""
        if self.feedback:
            if self._first is None:
                return 0
            return sum(1 for j in self._fb_seen if j >= self._first[0])
        return sum(1 for s in self._back if s >= self.steady_from_seq)

    @property
    def answered(self) -> int:
        """Commands back (echo) or carried back by a feedback frame (feedback), any phase."""
        return len(self._back)

    @property
    def last_seq(self) -> int:
        return max(self._sent_ns, default=-1)

    def on_sent(self, seq: int, t_ns: int) -> None:
        self._sent_ns[seq] = t_ns
        if self.first_sent_ns is None:
            self.first_sent_ns = t_ns
        self.last_sent_ns = t_ns

    def _sample(self, seq: int, t_ns: int, t_rx_ns: int, hold_s: float = 0.0) -> None:
        if seq >= self.steady_from_seq:
            rtt_s = (t_rx_ns - t_ns) / 1e9
            self.rtt.add(rtt_s)
            self.link_rtt.add(max(0.0, rtt_s - hold_s))
            self.hold.add(hold_s)
            if len(self._rtt_by_seq) < MAX_SAMPLES:
                self._rtt_by_seq.append((seq, rtt_s - hold_s))

    def on_echo(self, seq: int, sent_ns: int, t_rx_ns: int) -> str:
        """Account one echo: 'ok', 'duplicate' or 'corrupt'."""
        t_ns = self._sent_ns.get(seq)
        if t_ns is None or t_ns != sent_ns or t_rx_ns < t_ns:
            self.corrupt += 1
            return "corrupt"
        if seq in self._back:
            self.duplicated += 1
            return "duplicate"
        self._back.add(seq)
        if seq < self._highest:
            self.reordered += 1
        self._highest = max(self._highest, seq)
        self._sample(seq, t_ns, t_rx_ns)
        return "ok"

    def on_feedback(
        self, fb_seq: int, seq: int, sent_ns: int, commands_seen: int, t_rx_ns: int,
        hold_us: int = 0,
    ) -> str:
        """Account one feedback frame: 'ok', 'duplicate' or 'corrupt'."""
        t_ns = self._sent_ns.get(seq)
        if (t_ns is None or t_ns != sent_ns or t_rx_ns < t_ns or commands_seen < 1
                or commands_seen > seq + 1):  # fmt: skip
            self.corrupt += 1
            return "corrupt"
        if fb_seq in self._fb_seen:
            self.duplicated += 1
            return "duplicate"
        self._fb_seen.add(fb_seq)
        if fb_seq < self._fb_highest:
            self.reordered += 1
        self._fb_highest = max(self._fb_highest, fb_seq)
        if self._first is None and seq >= self.steady_from_seq - 1:
            self._first = (fb_seq, seq, commands_seen)
        if self._last is None or seq >= self._last[0]:
            self._last = (seq, commands_seen)
        self.newest_reported = max(self.newest_reported, seq)
        if seq not in self._back:  # the first feedback to carry this command
            self._back.add(seq)
            self._sample(seq, t_ns, t_rx_ns, min(hold_us / 1e6, (t_rx_ns - t_ns) / 1e9))
        return "ok"

    @property
    def complete(self) -> bool:
        if self.feedback:
            return self.newest_reported >= self.last_seq >= 0
        return len(self._back) >= len(self._sent_ns)

    # ------------------------------------------------------------------ result
    def _directions(self) -> dict[str, Any]:
        up_sent = self.sent
        if self._first is None or self._last is None:
            # nothing came back: a lost uplink cannot be told from a dead downlink (or no
            # far end at all), so neither direction is known
            return {"uplink": {"sent": up_sent, "lost": None, "unreported": None,
                               "loss_pct": None},
                    "downlink": {"sent": None, "received": 0, "lost": None, "loss_pct": None}}
        fb0, k0, c0 = self._first
        k1, c1 = self._last
        # every steady command counts: the far end had seen c1 of those up to k1 (radios
        # do not reorder), and one sent after k1 was never reported (lost, or still queued)
        up_seen = c1 - self._seen_before_steady(k0, c0)
        up_lost = max(0, up_sent - up_seen)
        down_sent = self._fb_highest - fb0 + 1
        down_got = self.received
        down_lost = max(0, down_sent - down_got)
        return {
            "uplink": {"sent": up_sent, "lost": up_lost,
                       "unreported": sum(1 for s in self._sent_ns if s > k1),
                       "loss_pct": _round(loss_pct(up_sent - up_lost, up_lost))},
            "downlink": {"sent": down_sent, "received": down_got, "lost": down_lost,
                         "loss_pct": _round(loss_pct(down_got, down_lost))},
        }  # fmt: skip

    def _seen_before_steady(self, k0: int, c0: int) -> int:
        """Warm-up commands the far end had seen, from the first steady feedback (k0, c0):
        of 0..k0 it had seen c0. Those of steady_from_seq..k0 (none, or the one or two
        sent since the last warm-up report) are taken as seen: a miss among them cannot
        be told from the warm-up's, so it is left out rather than guessed."""
        first = self.steady_from_seq
        if first == 0:
            return 0
        return max(0, c0 - sum(1 for s in self._sent_ns if first <= s <= k0))

    def _trend_ms(self) -> dict[str, float] | None:
        """Median round trip of the first and the last third of the steady state, less
        the wait for a feedback tick (which the far end's drifting clock sweeps on
        purpose: flyer.latency.farend); what is left grows only if a queue does."""
        samples = sorted(self._rtt_by_seq)
        if len(samples) < 9:
            return None
        third = len(samples) // 3
        first = statistics.median(r for _, r in samples[:third]) * 1e3
        last = statistics.median(r for _, r in samples[-third:]) * 1e3
        return {"first_third_ms": round(first, 2), "last_third_ms": round(last, 2),
                "growth_ms": round(last - first, 2)}  # fmt: skip

    def result(self) -> dict[str, Any]:
        span_s = (
            (self.last_sent_ns - self.first_sent_ns) / 1e9
            if self.first_sent_ns is not None and self.last_sent_ns is not None
            else 0.0
        )
        out: dict[str, Any] = {"rate_hz": self.rate_hz}
        if self.feedback:
            ways = self._directions()
            out.update(sent=self.sent, received=self.received,
                       loss_pct=_both_ways_pct(ways["uplink"], ways["downlink"]),
                       **ways, measured=len(self.rtt))  # fmt: skip
        else:
            pct = loss_pct(self.received, self.sent - self.received)
            out.update(sent=self.sent, received=self.received, loss_pct=_round(pct))
        out.update(
            nothing_back=not (self._back or self._fb_seen or self.corrupt),  # nor in the warm-up
            rtt_ms=self.rtt.summary(1e3, 2),
            **({"link_rtt_ms": self.link_rtt.summary(1e3, 2),
                "hold_ms": self.hold.summary(1e3, 2)} if self.feedback else {}),
            rtt_trend=self._trend_ms(),
            reordered=self.reordered,
            duplicated=self.duplicated,
            corrupt=self.corrupt,
            achieved_rate_hz=(
                round((len(self._sent_ns) - 1) / span_s, 2)
                if len(self._sent_ns) > 1 and span_s > 0 else None
            ),
        )  # fmt: skip
        return out


def _both_ways_pct(up: dict[str, Any], down: dict[str, Any]) -> float | None:
    """All packets lost over all sent, both ways; None when a direction is unknown."""
    if up["lost"] is None or down["lost"] is None:
        return None
    n, lost = up["sent"] + down["sent"], up["lost"] + down["lost"]
    return _round(loss_pct(n - lost, lost)) if n else None


def _round(value: float | None) -> float | None:
    return None if value is None else round(value, 2)
