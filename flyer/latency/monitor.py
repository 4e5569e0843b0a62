"""The link's latency figures in one place: what the session feeds and the daemon shows.

Pure: every method takes its time as an argument. The vehicle session feeds it every
packet's sequence number, TIMESYNC answers and the SiK radio's RADIO_STATUS; the
daemon feeds the command age (newest input sample used -> the command's bytes written).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

from flyer.latency.loss import LossTracker
from flyer.latency.stats import RollingStats
from flyer.latency.timesync import Timesync, TimesyncSample


@dataclass(frozen=True, slots=True)
class RadioStatus:
    """A SiK radio's own RADIO_STATUS (system 51, component 68): its figures, not the vehicle's.

    rssi / remrssi: signal at the local / remote radio (SiK units, dBm ~ rssi / 1.9 - 127);
    noise / remnoise: the same for background noise; txbuf: % free in the local radio's
    serial buffer (low = the radio cannot keep up); rxerrors: packets received broken;
    fixed: packets the error correction repaired.
    """

    rssi: int
    remrssi: int
    txbuf: int
    noise: int
    remnoise: int
    rxerrors: int
    fixed: int
    t_s: float

    def as_dict(self) -> dict[str, int]:
        return {"rssi": self.rssi, "remrssi": self.remrssi, "noise": self.noise,
                "remnoise": self.remnoise, "rxerrors": self.rxerrors, "fixed": self.fixed,
                "txbuf": self.txbuf}  # fmt: skip


class LinkLatency:
    """Round trip, clock offset, loss per link, radio figures and command age."""

    def __init__(
        self,
        window: int = 300,
        vehicle_sysid: int = 1,
        timesync_timeout_s: float = 5.0,
        resync_s: float = 1.0,
    ) -> None:
        self.vehicle_sysid = vehicle_sysid
        self.rtt = RollingStats(window)  # seconds
        self.command_age = RollingStats(window)  # seconds
        self.timesync = Timesync(timeout_s=timesync_timeout_s)
        self.loss = LossTracker(resync_s=resync_s)
        self.radio: RadioStatus | None = None
        self.radio_reports = 0
        self.offset_s = math.nan  # vehicle's boot clock minus our monotonic, newest probe

    # ------------------------------------------------------------------ feed
    def probe(self, now_ns: int) -> int:
        """A TIMESYNC probe leaves now: the ts1 to send (tc1 = 0)."""
        return self.timesync.request(now_ns)

    def on_timesync_answer(self, tc1_ns: int, ts1_ns: int, now_ns: int) -> TimesyncSample | None:
        sample = self.timesync.answer(tc1_ns, ts1_ns, now_ns)
        if sample is not None:
            self.rtt.add(sample.rtt_s)
            self.offset_s = sample.offset_s
        return sample

    def on_packet(self, sysid: int, compid: int, seq: int, now_s: float) -> None:
        self.loss.observe(sysid, compid, seq, now_s)

    def on_radio_status(self, status: RadioStatus) -> None:
        self.radio = status
        self.radio_reports += 1

    def on_command_written(self, input_t_s: float, written_t_s: float) -> None:
        """The command built from the input sample of `input_t_s` was written at `written_t_s`."""
        self.command_age.add(written_t_s - input_t_s)

    # ------------------------------------------------------------------ read
    def vehicle_loss_pct(self) -> float | None:
        return self.loss.loss_pct(self.vehicle_sysid)

    def status(self) -> dict[str, Any]:
        """The few figures of the status line."""
        loss = self.vehicle_loss_pct()
        rtt = self.rtt.median
        age = self.command_age.median
        out: dict[str, Any] = {
            "rtt_ms": round(rtt * 1e3, 1) if math.isfinite(rtt) else None,
            "loss_pct": round(loss, 1) if loss is not None else None,
            "cmd_age_ms": round(age * 1e3, 1) if math.isfinite(age) else None,
        }
        if self.radio is not None:
            out["rssi"] = f"{self.radio.rssi}/{self.radio.remrssi}"
            out["txbuf"] = self.radio.txbuf
        return out

    def summary(self) -> dict[str, Any]:
        """The summary keys: rtt_ms, loss_pct, command_age_ms, radio, and the details."""
        loss = self.vehicle_loss_pct()
        ts = self.timesync.counters
        return {
            "rtt_ms": self.rtt.summary(1e3),
            "loss_pct": round(loss, 3) if loss is not None else None,
            "command_age_ms": self.command_age.summary(1e3),
            "radio": (
                {**self.radio.as_dict(), "reports": self.radio_reports}
                if self.radio is not None else None
            ),
            "latency": {
                "timesync": {"sent": ts.sent, "answered": ts.answered, "lost": ts.lost,
                             "unmatched": ts.unmatched, "rejected": ts.rejected},
                # TIMESYNC's offset: the vehicle's clock, which counts from ITS boot, minus
                # flyer's monotonic clock, which counts from this machine's boot. Not a
                # latency, nor an error even with the simulator in the same process (it
                # boots when the flight starts): only its drift over a flight means anything.
                "vehicle_boot_clock_offset_ms": (
                    round(self.offset_s * 1e3, 3) if math.isfinite(self.offset_s) else None
                ),
                "links": {f"{s}:{c}": link.as_dict() for (s, c), link in self.loss.links.items()},
                "untracked_packets": self.loss.untracked,
            },
        }  # fmt: skip
