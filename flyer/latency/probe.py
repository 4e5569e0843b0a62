"""The frames of `flyer latency-test`: a sequence number and a send time, framed for a byte stream.

    a5 5a | size u8 | tag u8 | seq u32 | sent_ns i64 | body | zero padding | crc u16   (LE)

`size` is the whole frame (18..255 bytes; 21 by default, as the paper's commands). `tag`
tells one sweep step from another (7 bits), so a late echo from the previous frequency
is not taken for this one; its top bit marks feedback.

- A **command** (top bit clear) of 21 bytes or more has a body of `rate u16` (its
  emission rate, 0.1 Hz units) and `reply_size u8`: the far end answers with feedback of
  that size at that rate (the paper's protocol), or echoes the command itself when 0 (or
  when the command is shorter than 21 bytes and has no body).
- A **feedback** frame (top bit set; 30 bytes or more) carries the newest command the
  far end has seen (`seq`, `sent_ns` copied from it) and a body of `fb_seq u32` (its own
  number, from 0 in each step), `commands_seen u32` (commands of this step it has
  received up to and including that one) and `hold_us u32` (how long that command had
  waited at the far end for this feedback: the sampling delay, on the far end's clock).

The CRC (CRC-16/CCITT-FALSE over everything before it) and the size let a serial
loopback's byte stream be cut back into frames after line noise: a decoder
resynchronises on the next `a5 5a` and counts what it skipped.
"""

from __future__ import annotations

import binascii
import struct
from dataclasses import dataclass

MAGIC = b"\xa5\x5a"
_HEAD = struct.Struct("<2sBBIq")  # magic, size, tag, seq, sent_ns
_CRC = struct.Struct("<H")
MIN_SIZE = _HEAD.size + _CRC.size  # 18
MAX_SIZE = 255
MAX_BUFFER = 4096  # a stream decoder never holds more than this
FEEDBACK_BIT = 0x80
_COMMAND_BODY = struct.Struct("<HB")  # rate (0.1 Hz), reply size
_FEEDBACK_BODY = struct.Struct("<III")  # fb_seq, commands_seen, hold_us
COMMAND_MIN_SIZE = _HEAD.size + _COMMAND_BODY.size + _CRC.size  # 21
FEEDBACK_MIN_SIZE = _HEAD.size + _FEEDBACK_BODY.size + _CRC.size  # 30
MAX_RATE_HZ = 0xFFFF / 10


@dataclass(frozen=True, slots=True)
class Probe:
    tag: int  # as on the wire: the step's 7 bits, and FEEDBACK_BIT on feedback
    seq: int
    sent_ns: int
    size: int
    rate_hz: float = 0.0  # command: its emission rate (0: not given)
    reply_size: int = 0  # command: the feedback size it asks for (0: echo it)
    fb_seq: int = -1  # feedback: its own number in the step
    commands_seen: int = -1  # feedback: commands of the step received so far
    hold_us: int = 0  # feedback: how long the command waited at the far end for it

    @property
    def feedback(self) -> bool:
        return bool(self.tag & FEEDBACK_BIT) and self.fb_seq >= 0

    @property
    def step_tag(self) -> int:
        return self.tag & ~FEEDBACK_BIT & 0xFF


def _crc(data: bytes | bytearray | memoryview) -> int:
    return binascii.crc_hqx(data, 0xFFFF)


def encode_probe(
    tag: int, seq: int, sent_ns: int, size: int = 21, rate_hz: float = 0.0, reply_size: int = 0
) -> bytes:
    """One command of `size` bytes (with its rate and reply size when it has room)."""
    if not MIN_SIZE <= size <= MAX_SIZE:
        raise ValueError(f"size must be {MIN_SIZE}..{MAX_SIZE} bytes, got {size}")
    body = _HEAD.pack(MAGIC, size, tag & 0xFF, seq & 0xFFFFFFFF, sent_ns)
    if size >= COMMAND_MIN_SIZE:
        rate = max(0, min(0xFFFF, round(rate_hz * 10)))
        body += _COMMAND_BODY.pack(rate, reply_size & 0xFF)
    body += bytes(size - _CRC.size - len(body))
    return body + _CRC.pack(_crc(body))


def encode_feedback(
    tag: int, seq: int, sent_ns: int, fb_seq: int, commands_seen: int, size: int = 56,
    hold_us: int = 0,
) -> bytes:
    """One feedback frame of `size` bytes (FEEDBACK_MIN_SIZE..MAX_SIZE)."""
    if not FEEDBACK_MIN_SIZE <= size <= MAX_SIZE:
        raise ValueError(f"feedback size must be {FEEDBACK_MIN_SIZE}..{MAX_SIZE} bytes, got {size}")
    body = _HEAD.pack(MAGIC, size, (tag | FEEDBACK_BIT) & 0xFF, seq & 0xFFFFFFFF, sent_ns)
    body += _FEEDBACK_BODY.pack(fb_seq & 0xFFFFFFFF, commands_seen & 0xFFFFFFFF,
                                max(0, min(0xFFFFFFFF, hold_us)))
    body += bytes(size - _CRC.size - len(body))
    return body + _CRC.pack(_crc(body))


def _decode(frame: bytes) -> Probe:
    _, size, tag, seq, sent_ns = _HEAD.unpack_from(frame)
    if tag & FEEDBACK_BIT:
        if size >= FEEDBACK_MIN_SIZE:
            fb_seq, seen, hold = _FEEDBACK_BODY.unpack_from(frame, _HEAD.size)
            return Probe(tag, seq, sent_ns, size, fb_seq=fb_seq, commands_seen=seen,
                         hold_us=hold)
        return Probe(tag, seq, sent_ns, size)
    if size >= COMMAND_MIN_SIZE:
        rate, reply = _COMMAND_BODY.unpack_from(frame, _HEAD.size)
        return Probe(tag, seq, sent_ns, size, rate_hz=rate / 10, reply_size=reply)
    return Probe(tag, seq, sent_ns, size)


def _valid(frame: bytes | bytearray) -> bool:
    size = len(frame)
    (crc,) = _CRC.unpack_from(frame, size - _CRC.size)
    return crc == _crc(frame[: size - _CRC.size])


class ProbeDecoder:
    """`feed(bytes) -> list[Probe]`; junk and broken frames are counted, never raised."""

    def __init__(self) -> None:
        self._buf = bytearray()
        self.frames = 0
        self.bad_frames = 0  # right magic and size, wrong CRC
        self.junk_bytes = 0  # skipped while looking for a frame

    def reset(self) -> None:
        """Forget a partial frame (between datagrams: one datagram, whole frames)."""
        self.junk_bytes += len(self._buf)
        self._buf.clear()

    def feed(self, data: bytes) -> list[Probe]:
        buf = self._buf
        buf += data
        if len(buf) > MAX_BUFFER:  # a stream of junk must not grow us
            cut = len(buf) - MAX_BUFFER
            del buf[:cut]
            self.junk_bytes += cut
        out: list[Probe] = []
        while True:
            at = buf.find(MAGIC)
            if at < 0:
                keep = 1 if buf.endswith(MAGIC[:1]) else 0
                self.junk_bytes += len(buf) - keep
                del buf[: len(buf) - keep]
                return out
            if at:
                self.junk_bytes += at
                del buf[:at]
            if len(buf) < 3:
                return out
            size = buf[2]
            if size < MIN_SIZE:
                self.junk_bytes += 1
                del buf[:1]
                continue
            if len(buf) < size:
                # Waiting for the rest; unless this was a false start (junk that looks
                # like a header) and a whole good frame already sits behind it.
                later = self._good_frame_after(buf)
                if later < 0:
                    return out
                self.junk_bytes += later
                del buf[:later]
                continue
            frame = bytes(buf[:size])
            if not _valid(frame):
                self.bad_frames += 1
                self.junk_bytes += 1
                del buf[:1]  # a false start: look again from the next byte
                continue
            out.append(_decode(frame))
            self.frames += 1
            del buf[:size]

    @staticmethod
    def _good_frame_after(buf: bytearray) -> int:
        """Where a complete, valid frame starts after position 0, or -1."""
        at = buf.find(MAGIC, 1)
        while at >= 0:
            if at + 3 <= len(buf):
                size = buf[at + 2]
                if MIN_SIZE <= size <= len(buf) - at and _valid(buf[at : at + size]):
                    return at
            at = buf.find(MAGIC, at + 1)
        return -1
