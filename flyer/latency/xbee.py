"""Emulated Digi XBee pairs: XBee-PRO 802.15.4 and XBee Wi-Fi, from Digi's manuals.

Both are CSMA radios on a shared channel (no time slots, unlike SiK's TDM): a radio
with data listens, backs off a random number of slots, transmits when the channel is
clear, and waits for the receiver's acknowledgement; no acknowledgement (a collision,
or `loss_pct`) means a retry, up to the retry limit, then the packet is lost. Two
radios that find the channel clear within one turnaround of each other collide.

In transparent mode (how a MAVLink autopilot uses them) the module cuts the serial byte
stream into RF packets itself: a packet leaves after `RO` character times of silence on
the serial line or as soon as a packet's worth of bytes is waiting (Digi: "RO
(Packetization Timeout)", default 3 character times; the 802.15.4 module's packet holds
100 bytes). Frames are not known to it: a packet may end inside a frame.

Parameters and sources (docs/latency.md lists them with the figures they give):

- XBee-PRO 802.15.4 (Digi 90000982, "XBee/XBee-PRO RF Modules 802.15.4", v1.xEx):
  250 kbit/s O-QPSK (32 us a byte), RO 3, 100-byte RF payload, DI buffer 202 bytes,
  MAC mode 0 (acknowledged), three MAC retries ("in addition to the three retries
  provided by the 802.15.4 MAC", XBee retries RR 0). IEEE 802.15.4-2003 unslotted
  CSMA-CA: backoff unit 20 symbols (320 us), macMinBE 3, macMaxBE 5, 4 backoffs before
  a channel access failure, CCA 8 symbols, turnaround 12 symbols, ACK 11 bytes, ACK
  wait 54 symbols, LIFS 40 symbols; 17 bytes of PHY and MAC framing (16-bit addresses).
- XBee Wi-Fi (Digi 90002124 / 90002180, S6B): the laptop's own Wi-Fi at the ground end
  (no serial line), the module and its serial port at the drone; RO 3 on its serial
  side. IEEE 802.11g OFDM at 54 Mbit/s (DCF: slot 9 us, SIFS 10 us, DIFS 28 us, CWmin
  15 doubling to 1023, short retry limit 7, 20 us preamble + 6 us signal extension,
  ACK at 24 Mbit/s); 64 bytes of MAC/LLC/IP/UDP framing; one hop (the laptop joined to
  the module's network, no access point in between).

Not modelled: RF itself (range, fading: `loss_pct` stands for it), the modules' own
processing time between serial and RF (Digi publishes none), 802.11 power save and
rate adaptation, hidden terminals.
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass
from typing import Any

from flyer.latency.pair import AIR, GROUND, MODEL_EVENT, FarEnd, Frame, RadioPair

_EPS_S = 1e-9


@dataclass(frozen=True, slots=True)
class CsmaParams:
    """One CSMA radio pair's settings; `xbee_pro()` and `xbee_wifi()` are the devices."""

    name: str
    baud: int  # the drone-side serial line (and the ground's, unless ground_baud)
    ground_baud: float  # the laptop's side: inf when the laptop is on the air itself
    ro_chars: int  # packetization timeout, character times (Digi's RO)
    max_payload_bytes: int  # one RF packet
    buffer_bytes: int  # serial in, waiting for the air (Digi's DI / serial receive buffer)
    out_buffer_bytes: int  # from the air, waiting for the serial port
    byte_s: float  # one byte on the air
    frame_overhead_bytes: int  # PHY + MAC framing of a data packet
    preamble_s: float  # fixed air time of any packet (802.11's PLCP; 802.15.4: in bytes)
    slot_s: float  # backoff slot
    cca_s: float  # listening before sending (802.11: DIFS)
    turnaround_s: float  # receive to transmit
    ack_s: float  # from the end of a data packet to the end of its ACK
    ack_timeout_s: float  # from the end of a data packet until the sender gives up on the ACK
    ifs_s: float  # after an acknowledged packet, before the next
    min_be: int  # backoff exponent: random 0 .. 2**be - 1 slots (802.11: CW = 2**be - 1)
    max_be: int
    max_backoffs: int | None  # busy channel this often in a row: drop (None: wait on)
    retries: int  # after the first attempt
    loss_pct: float = 0.0  # each attempt's data packet lost (RF), drawn per attempt
    seed: int = 0
    packet_bits_per_symbol: int = 0  # 802.11 OFDM: data bits per 4 us symbol (0: bytes)

    def __post_init__(self) -> None:
        checks = (
            (self.baud > 0, f"baud must be positive, got {self.baud}"),
            (0 <= self.loss_pct <= 100, f"loss must be 0..100 %, got {self.loss_pct}"),
            (self.buffer_bytes >= 1, f"buffer must be >= 1 byte, got {self.buffer_bytes}"),
            (self.ro_chars >= 0, f"RO must be >= 0 character times, got {self.ro_chars}"),
        )
        for ok, why in checks:
            if not ok:
                raise ValueError(why)

    @property
    def ro_s(self) -> float:
        return self.ro_chars * 10 / self.baud

    def air_time_s(self, payload_bytes: int) -> float:
        """A data packet of `payload_bytes` on the air."""
        total = payload_bytes + self.frame_overhead_bytes
        if self.packet_bits_per_symbol:  # 802.11 OFDM: SERVICE 16 bits + tail 6
            symbols = math.ceil((16 + 8 * total + 6) / self.packet_bits_per_symbol)
            return self.preamble_s + symbols * 4e-6
        return self.preamble_s + total * self.byte_s

    def mean_exchange_s(self, payload_bytes: int) -> float:
        """One packet, clear channel: mean backoff, listen, send, ACK, spacing."""
        backoff_s = (2**self.min_be - 1) / 2 * self.slot_s
        return (backoff_s + self.cca_s + self.turnaround_s + self.air_time_s(payload_bytes)
                + self.ack_s + self.ifs_s)  # fmt: skip

    def capacity_bytes_per_s(self, frame_bytes: int) -> float:
        """One direction alone, its queue always full of `frame_bytes` frames."""
        frame_bytes = max(1, frame_bytes)
        per_packet = max(1, self.max_payload_bytes // frame_bytes) * frame_bytes
        air = per_packet / self.mean_exchange_s(per_packet)
        return min(air, self.baud / 10)

    def describe(self) -> dict[str, Any]:
        out = {k: (None if isinstance(v, float) and math.isinf(v) else v)
               for k, v in asdict(self).items()}  # fmt: skip
        out.update(
            ro_ms=round(self.ro_s * 1e3, 3),
            air_ms_21=round(self.air_time_s(21) * 1e3, 3),
            air_ms_56=round(self.air_time_s(56) * 1e3, 3),
            exchange_ms_56=round(self.mean_exchange_s(56) * 1e3, 3),
        )
        return out


def xbee_pro(**overrides: Any) -> CsmaParams:
    """XBee-PRO 802.15.4 at its factory settings, the serial line at `baud`."""
    symbol_s = 16e-6  # 2.4 GHz O-QPSK: 62.5 ksymbol/s, 2 symbols a byte
    values: dict[str, Any] = dict(
        name="xbee-pro", baud=57600, ground_baud=0.0, ro_chars=3, max_payload_bytes=100,
        buffer_bytes=202, out_buffer_bytes=202, byte_s=2 * symbol_s,
        # SHR 5 + PHR 1 + FCF 2 + seq 1 + PAN 2 + dst 2 + src 2 + FCS 2
        frame_overhead_bytes=17, preamble_s=0.0,
        slot_s=20 * symbol_s, cca_s=8 * symbol_s, turnaround_s=12 * symbol_s,
        ack_s=12 * symbol_s + 11 * 2 * symbol_s, ack_timeout_s=54 * symbol_s,
        ifs_s=40 * symbol_s, min_be=3, max_be=5, max_backoffs=4, retries=3,
    )  # fmt: skip
    values.update(overrides)
    return CsmaParams(**values)


def xbee_wifi(**overrides: Any) -> CsmaParams:
    """XBee Wi-Fi (S6B) at the drone, the laptop's Wi-Fi at the ground, 802.11g 54 Mbit/s."""
    slot_s, sifs_s = 9e-6, 10e-6
    ack_air_s = 20e-6 + math.ceil((16 + 14 * 8 + 6) / 96) * 4e-6 + 6e-6  # 14 B at 24 Mbit/s
    values: dict[str, Any] = dict(
        name="xbee-wifi", baud=57600, ground_baud=math.inf, ro_chars=3,
        max_payload_bytes=1392, buffer_bytes=2048, out_buffer_bytes=2048,
        byte_s=0.0, frame_overhead_bytes=64,  # MAC 24 + LLC/SNAP 8 + IP 20 + UDP 8 + FCS 4
        preamble_s=20e-6 + 6e-6, packet_bits_per_symbol=216,
        slot_s=slot_s, cca_s=sifs_s + 2 * slot_s, turnaround_s=1e-6,
        ack_s=sifs_s + ack_air_s, ack_timeout_s=sifs_s + slot_s + ack_air_s, ifs_s=0.0,
        min_be=4, max_be=10, max_backoffs=None, retries=7,
    )  # fmt: skip
    values.update(overrides)
    return CsmaParams(**values)


# ====================================================================== the model
_RO, _CCA, _TX_END, _DONE = MODEL_EVENT, MODEL_EVENT + 1, MODEL_EVENT + 2, MODEL_EVENT + 3


@dataclass(slots=True)
class _Attempt:
    parts: list[tuple[Frame, bool]]
    nbytes: int
    tries: int = 0
    backoffs: int = 0
    be: int = 0
    start_s: float = math.inf  # on the air from
    end_s: float = -math.inf  # data over
    busy_until_s: float = -math.inf  # ... and its ACK
    collided: bool = False


class CsmaRadioPair(RadioPair):
    """Two CSMA radios (the XBees) on one channel; the same interface as SikRadioPair."""

    def __init__(
        self,
        params: CsmaParams,
        start_s: float = 0.0,
        *,
        loopback_air: bool = False,
        far_end: FarEnd | None = None,
    ) -> None:
        super().__init__(params, start_s, loopback_air=loopback_air, far_end=far_end)
        self._tx: list[_Attempt | None] = [None, None]
        self._ro_due: list[float] = [math.inf, math.inf]

    def capacity_bytes_per_s(self, frame_bytes: int) -> float:
        return self.params.capacity_bytes_per_s(frame_bytes)

    # ------------------------------------------------------------ packetization
    def _streams(self, end: int) -> bool:
        """Transparent mode on a serial line cuts the byte stream (the laptop's NIC: no)."""
        return self.line_s(end) > 0

    def _kick(self, end: int, t_s: float) -> None:
        e, p = self.ends[end], self.params
        if self._tx[end] is not None or not e.queue:
            return
        if not self._streams(end) or e.queue_bytes >= p.max_payload_bytes:
            self._start(end, t_s)
            return
        due_s = max(e.last_in_s, e.in_free_s) + p.ro_s  # silence on the line, then send
        if due_s <= t_s + _EPS_S:
            self._start(end, t_s)
        elif due_s != self._ro_due[end]:
            self._ro_due[end] = due_s
            self.at(due_s, _RO, end)

    def _start(self, end: int, t_s: float) -> None:
        p = self.params
        if self._streams(end):
            parts, nbytes = self._cut(end, p.max_payload_bytes)
        else:  # one datagram, one packet
            parts, nbytes = self.pop_packet(end, p.max_payload_bytes, p.max_payload_bytes)
        if not parts:
            return
        att = _Attempt(parts, nbytes, be=p.min_be)
        self._tx[end] = att
        self._access(end, att, t_s)

    def _cut(self, end: int, room: int) -> tuple[list[tuple[Frame, bool]], int]:
        """The first `room` bytes of the stream, wherever the frames end."""
        e = self.ends[end]
        parts: list[tuple[Frame, bool]] = []
        used = 0
        while e.queue and used < room:
            q = e.queue[0]
            take = min(q.left, room - used)
            q.left -= take
            used += take
            e.queue_bytes -= take
            parts.append((q.frame, q.left == 0))
            if q.left == 0:
                e.queue.popleft()
        self.stats[end].queue_bytes = e.queue_bytes
        return parts, used

    # ------------------------------------------------------------ medium access
    def _access(self, end: int, att: _Attempt, t_s: float) -> None:
        slots = self.rng.randrange(2**att.be)
        self.at(t_s + slots * self.params.slot_s + self.params.cca_s, _CCA, end)

    def _on_event(self, kind: int, args: tuple[Any, ...], t_s: float) -> None:
        end = args[0]
        if kind == _RO:
            if t_s == self._ro_due[end]:
                self._ro_due[end] = math.inf
                self._kick(end, t_s)
        elif kind == _CCA:
            self._on_cca(end, t_s)
        elif kind == _TX_END:
            self._on_tx_end(end, t_s)
        elif kind == _DONE:
            self._tx[end] = None
            self._kick(end, t_s)

    def _on_cca(self, end: int, t_s: float) -> None:
        p, att = self.params, self._tx[end]
        assert att is not None
        other = self._tx[1 - end]
        if other is not None and other.start_s <= t_s < other.busy_until_s:
            att.backoffs += 1
            att.be = min(att.be + 1, p.max_be)
            if p.max_backoffs is not None and att.backoffs > p.max_backoffs:
                self._give_up(end, att, t_s)  # channel access failure
                return
            # 802.11 freezes its count while the channel is busy: start again after it
            self._access(end, att, other.busy_until_s if p.max_backoffs is None else t_s)
            return
        att.start_s = t_s + p.turnaround_s
        att.end_s = att.start_s + p.air_time_s(att.nbytes)
        att.busy_until_s = att.end_s + p.ack_s
        if (other is not None and other.start_s < att.busy_until_s
                and att.start_s < other.busy_until_s):  # fmt: skip
            att.collided = other.collided = True  # both heard a clear channel: both lost
        st = self.stats[end]
        st.air_packets += 1
        st.air_bytes += att.nbytes
        self.at(att.end_s, _TX_END, end)

    def _on_tx_end(self, end: int, t_s: float) -> None:
        p, att = self.params, self._tx[end]
        assert att is not None
        lost = att.collided or (p.loss_pct > 0 and self.rng.random() * 100.0 < p.loss_pct)
        if not lost:
            self._air_arrival(1 - end, att.parts, t_s)
            self.at(att.busy_until_s + p.ifs_s, _DONE, end)
            return
        self.stats[end].air_packets_lost += 1
        if att.tries < p.retries:
            att.tries += 1
            self.stats[end].retries += 1
            att.backoffs = 0
            att.be = min(p.min_be + att.tries, p.max_be) if p.max_backoffs is None else p.min_be
            att.start_s, att.end_s, att.busy_until_s = math.inf, -math.inf, -math.inf
            att.collided = False
            self._access(end, att, t_s + p.ack_timeout_s)
            return
        self._give_up(end, att, t_s + p.ack_timeout_s)

    def _give_up(self, end: int, att: _Attempt, t_s: float) -> None:
        for frame, _ in att.parts:
            frame.lost = True
        self._air_arrival(1 - end, att.parts, t_s)  # counted where its frames end
        att.start_s, att.busy_until_s = math.inf, -math.inf
        self.at(t_s + self.params.ifs_s, _DONE, end)


__all__ = ["AIR", "GROUND", "CsmaParams", "CsmaRadioPair", "xbee_pro", "xbee_wifi"]
