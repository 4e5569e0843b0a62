"""The tlog format, as MAVProxy, QGroundControl and Mission Planner write it.

Each record is an 8-byte big-endian count of microseconds since the UNIX epoch followed by
one raw MAVLink packet (v1 or v2, signature included), and nothing else: no file header,
no separators. pymavlink's `mavutil.mavlink_connection(path)`, `mavlogdump.py`,
MAVExplorer and UAVLogViewer open such a file as it is.

Both directions share one file. As in MAVProxy, the low two bits of the timestamp carry a
link number (pymavlink reads it back as `msg._link`): `LINK_VEHICLE` (0) for what the
vehicle sent, `LINK_SENT` (3) for what flyer sent (MAVProxy's `master_send_callback`
does the same); the timestamp loses 3 us of resolution, which nothing here needs.

Pure: `encode_record` and `TlogDecoder.feed(data) -> list[TlogRecord]` take bytes and
return bytes/records, no clock and no file. `read_tlog(path)` is the file reader for
others (the course scorer, `flyer replay`): every packet with its UNIX time, tolerant of a
truncated last record (a flight killed mid-write) and of garbage in the middle (counted,
skipped until the next plausible record).
"""

from __future__ import annotations

import struct
from collections.abc import Iterable, Iterator
from dataclasses import dataclass, field
from pathlib import Path

from pymavlink.dialects.v20 import ardupilotmega as mavlink2

MAVLinkMessage = mavlink2.MAVLink_message

LINK_VEHICLE = 0  # packets the vehicle sent (as MAVProxy logs its master link 0)
LINK_SENT = 3  # packets flyer sent to the vehicle (MAVProxy: "linknum 3")

_STAMP = struct.Struct(">Q")
STAMP_LEN = 8
_V1, _V2 = mavlink2.PROTOCOL_MARKER_V1, mavlink2.PROTOCOL_MARKER_V2
_SIGNED = mavlink2.MAVLINK_IFLAG_SIGNED
_SIGNATURE_LEN = mavlink2.MAVLINK_SIGNATURE_BLOCK_LEN
# After garbage, a candidate record is believed only if its time is this close to the last
# good one (pymavlink's mavlogfile uses the same three days).
_RESYNC_WINDOW_S = 3 * 24 * 3600.0
READ_CHUNK_BYTES = 1 << 20


def encode_record(t_unix_s: float, packet: bytes, link: int = LINK_VEHICLE) -> bytes:
    """One tlog record: the stamp (link number in its low two bits), then the packet."""
    usec = (int(t_unix_s * 1e6) & ~3) | (link & 3)
    return _STAMP.pack(usec) + packet


def record_stamp(record: bytes) -> int:
    """A record's stamp as pymavlink reads its time: microseconds, link number included."""
    return _STAMP.unpack_from(record)[0]


def restamped(record: bytes, not_before: int) -> bytes:
    """The record at the first stamp from `not_before` on that keeps its link number."""
    stamp = (not_before & ~3) | (record[STAMP_LEN - 1] & 3)
    if stamp < not_before:
        stamp += 4
    return _STAMP.pack(stamp) + record[STAMP_LEN:]


def packet_length(buf: bytes | bytearray | memoryview, start: int) -> int:
    """Length of the MAVLink packet at `start` from its header; 0 if not a packet start,
    -1 if the header is not all there yet."""
    if start >= len(buf):
        return -1
    magic = buf[start]
    if magic == _V2:
        if start + 3 > len(buf):
            return -1
        extra = _SIGNATURE_LEN if buf[start + 2] & _SIGNED else 0
        return buf[start + 1] + 12 + extra  # 10 header + payload + 2 CRC (+ signature)
    if magic == _V1:
        if start + 2 > len(buf):
            return -1
        return buf[start + 1] + 8  # 6 header + payload + 2 CRC
    return 0


def packet_msgid(packet: bytes | bytearray) -> int:
    """The message id from a packet's header (v1 or v2), without decoding the payload."""
    if packet[0] == _V2:
        return packet[7] | (packet[8] << 8) | (packet[9] << 16)
    return packet[5]


@dataclass(frozen=True, slots=True)
class TlogRecord:
    """One record: UNIX time (s), link number (`LINK_VEHICLE`, `LINK_SENT`), raw packet."""

    t_unix_s: float
    link: int
    packet: bytes

    @property
    def msgid(self) -> int:
        return packet_msgid(self.packet)


@dataclass(slots=True)
class TlogCounters:
    records: int = 0
    skipped_bytes: int = 0  # garbage between records (a corrupt or foreign file)
    resyncs: int = 0  # times the decoder lost and found the record boundary
    bad_packets: int = 0  # framed right but the CRC fails (read_tlog only)
    truncated_bytes: int = 0  # an incomplete last record (a flight killed mid-write)


@dataclass(slots=True)
class TlogDecoder:
    """Split a tlog byte stream into records, in pieces of any size.

    Only framing is checked here (a MAVLink marker after each stamp, a plausible time);
    CRCs are the packet decoder's job. `finish()` at the end of the data counts an
    incomplete last record instead of raising.
    """

    counters: TlogCounters = field(default_factory=TlogCounters)
    _buf: bytearray = field(default_factory=bytearray)
    _last_t_s: float | None = None

    def feed(self, data: bytes | bytearray | memoryview) -> list[TlogRecord]:
        buf = self._buf
        buf += data
        out: list[TlogRecord] = []
        pos = 0
        n = len(buf)
        while n - pos >= STAMP_LEN + 1:
            length = packet_length(buf, pos + STAMP_LEN)
            if length < 0:
                break  # header incomplete: wait for more
            (usec,) = _STAMP.unpack_from(buf, pos)
            t_s = (usec & ~3) * 1e-6
            plausible = length > 0 and (
                self._last_t_s is None or abs(t_s - self._last_t_s) <= _RESYNC_WINDOW_S
            )
            if not plausible:
                pos = self._resync(buf, pos + 1)
                continue
            end = pos + STAMP_LEN + length
            if end > n:
                break  # packet incomplete: wait for more
            out.append(TlogRecord(t_s, usec & 3, bytes(buf[pos + STAMP_LEN : end])))
            self._last_t_s = t_s
            pos = end
        self.counters.records += len(out)
        del buf[:pos]
        return out

    def _resync(self, buf: bytearray, start: int) -> int:
        """Skip to the next offset that could start a record; count what was skipped."""
        self.counters.resyncs += 1
        pos = start
        n = len(buf)
        while n - pos >= STAMP_LEN + 1:
            if buf[pos + STAMP_LEN] in (_V1, _V2):
                (usec,) = _STAMP.unpack_from(buf, pos)
                t_s = usec * 1e-6
                if self._last_t_s is None or abs(t_s - self._last_t_s) <= _RESYNC_WINDOW_S:
                    break
            pos += 1
        self.counters.skipped_bytes += pos - (start - 1)
        return pos

    def finish(self) -> int:
        """End of data: count and drop an incomplete last record; return its size."""
        left = len(self._buf)
        self.counters.truncated_bytes += left
        self._buf.clear()
        return left


def decode_packet(mav: mavlink2.MAVLink, record: TlogRecord) -> MAVLinkMessage | None:
    """The message of `record`, stamped as pymavlink stamps it; None if its CRC fails.

    Message ids this dialect lacks come back as `MAVLink_unknown` (type UNKNOWN_<id>),
    as pymavlink's own reader gives them.
    """
    try:
        msg = mav.decode(bytearray(record.packet))
    except (mavlink2.MAVError, struct.error, IndexError, ValueError, TypeError):
        return None
    msg._timestamp = record.t_unix_s
    msg._link = record.link
    return msg


def iter_tlog_records(
    path: str | Path, counters: TlogCounters | None = None
) -> Iterator[TlogRecord]:
    """Every framed record of the file at `path`, undecoded (fast: no CRC, no payload)."""
    decoder = TlogDecoder(counters if counters is not None else TlogCounters())
    with open(path, "rb") as f:
        while chunk := f.read(READ_CHUNK_BYTES):
            yield from decoder.feed(chunk)
    decoder.finish()


def read_tlog(
    path: str | Path,
    types: Iterable[str] | None = None,
    *,
    counters: TlogCounters | None = None,
) -> Iterator[tuple[float, MAVLinkMessage]]:
    """Every packet of a tlog as (UNIX seconds, message), decoded with ardupilotmega.

    `types` (e.g. {"GLOBAL_POSITION_INT", "ATTITUDE"}) decodes only those message types,
    picked by the header's id before any decoding. Each message also carries
    `_timestamp` (the same UNIX seconds) and `_link` (`LINK_VEHICLE` or `LINK_SENT`);
    `msg.get_srcSystem()` says who sent it. Packets whose CRC fails are skipped and
    counted in `counters.bad_packets`; an incomplete last record ends the file quietly
    (`counters.truncated_bytes`). Raises OSError only for a file that cannot be opened.
    """
    counters = counters if counters is not None else TlogCounters()
    wanted: set[int] | None = None
    if types is not None:
        by_name = {cls.msgname: msgid for msgid, cls in mavlink2.mavlink_map.items()}
        wanted = {by_name[t] for t in types if t in by_name}
    mav = mavlink2.MAVLink(None)
    mav.robust_parsing = True
    for record in iter_tlog_records(path, counters):
        if wanted is not None and record.msgid not in wanted:
            continue
        msg = decode_packet(mav, record)
        if msg is None:
            counters.bad_packets += 1
            continue
        yield record.t_unix_s, msg
