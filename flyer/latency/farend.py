"""The drone's side of the paper's Fig. 11 protocol: feedback at the command rate.

The paper measured "the time between the emission of commands from the laptop and the
reception of them through the feedbacks", commands of 21 bytes and feedback of 56, "the
commands and feedbacks are emitted at the same frequency". So the far end does not
echo: it runs its own clock at the commands' rate and each feedback carries the newest
command it has seen (flyer.latency.probe: `encode_feedback`). A command therefore waits
for the next feedback tick, on average half a period: part of what the paper measured
(its "ideally, the frequency should be infinite").

Two independent clocks at the same nominal rate keep a phase that drifts slowly; which
phase a short run gets is luck. So that a run measures the mean over phases instead,
this clock runs fast by one period every `sweep_s` (10 s: at 5 Hz, 2 %; at 60 Hz,
0.17 %): over 10 s of steady state the phase between commands and feedback takes every
value once.

Pure: times are arguments. Used on the emulated radio's clock (flyer.latency.pair, the
far end of `--link loopback-radio`) and on the wall clock by `flyer echo`.
"""

from __future__ import annotations

import math

from flyer.latency.probe import FEEDBACK_MIN_SIZE, ProbeDecoder, encode_feedback

PHASE_SWEEP_S = 10.0  # the feedback clock gains one period in this long
IDLE_S = 1.0  # no command for this long: stop the feedback


class FeedbackFarEnd:
    """Answers commands: feedback at their rate when they ask for it, else an echo."""

    def __init__(self, *, sweep_s: float = PHASE_SWEEP_S, idle_s: float = IDLE_S) -> None:
        self.sweep_s = sweep_s
        self.idle_s = idle_s
        self._decoder = ProbeDecoder()
        self.tag: int | None = None
        self.rate_hz = 0.0
        self.reply_size = 0
        # (seq, sent_ns, arrival) of the newest command
        self.newest: tuple[int, int, float] | None = None
        self.seen = 0  # commands of this step received
        self.fb_seq = 0  # feedback sent in this step
        self._next_s = math.inf
        self._last_command_s = -math.inf
        self.echoed = 0
        self.feedback_sent = 0
        self.skipped = 0  # ticks missed (a late clock catches up, it does not burst)

    def on_frame(self, data: bytes, t_s: float) -> list[bytes]:
        """A frame (or datagram) from the commands' side at `t_s`; what to send back now."""
        self._decoder.reset()  # one datagram / delivered frame: whole frames
        asked = False
        for probe in self._decoder.feed(data):
            if probe.feedback or probe.reply_size < FEEDBACK_MIN_SIZE or probe.rate_hz <= 0:
                continue
            asked = True
            self._command(probe.step_tag, probe.seq, probe.sent_ns, probe.rate_hz,
                          probe.reply_size, t_s)  # fmt: skip
        if asked:
            return []
        self.echoed += 1
        return [data]  # anything else goes back as it came (flyer echo's old job)

    def _command(
        self, tag: int, seq: int, sent_ns: int, rate_hz: float, reply_size: int, t_s: float
    ) -> None:
        if tag != self.tag or rate_hz != self.rate_hz or reply_size != self.reply_size:
            # a new step: its own numbering, its own clock (first tick half a period on)
            self.tag, self.rate_hz, self.reply_size = tag, rate_hz, reply_size
            self.newest, self.seen, self.fb_seq = None, 0, 0
            self._next_s = t_s + 0.5 / rate_hz
        elif not math.isfinite(self._next_s) or t_s - self._last_command_s > self.idle_s:
            self._next_s = t_s + 0.5 / rate_hz  # the same step resumed after a silence
        self.seen += 1
        if self.newest is None or seq > self.newest[0]:
            self.newest = (seq, sent_ns, t_s)
        self._last_command_s = t_s

    @property
    def period_s(self) -> float:
        """The feedback clock's period: the commands' period, less 1/(rate * sweep_s) of it."""
        if self.rate_hz <= 0:
            return math.inf
        period_s = 1.0 / self.rate_hz
        return period_s * (1.0 - period_s / self.sweep_s)

    def next_tick_s(self) -> float:
        """When the next feedback is due; inf when no command came for `idle_s`."""
        if self._next_s > self._last_command_s + self.idle_s:
            return math.inf
        return self._next_s

    def tick(self, t_s: float) -> list[bytes]:
        """The feedback due at `t_s` (none if early or idle)."""
        due_s = self.next_tick_s()
        if t_s < due_s - 1e-9 or self.tag is None or self.newest is None:
            return []
        seq, sent_ns, arrived_s = self.newest
        hold_us = round((t_s - arrived_s) * 1e6)
        frame = encode_feedback(self.tag, seq, sent_ns, self.fb_seq, self.seen, self.reply_size,
                                hold_us)  # fmt: skip
        self.fb_seq += 1
        self.feedback_sent += 1
        period_s = self.period_s
        nxt = self._next_s + period_s
        if nxt <= t_s:  # we are late by more than a period: skip, as an autopilot's loop does
            missed = math.floor((t_s - nxt) / period_s) + 1
            self.skipped += missed
            nxt += missed * period_s
        self._next_s = nxt
        return [frame]
