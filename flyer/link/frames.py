"""MAVLink frames cut and checked in a few C calls; payloads decoded only when read.

pymavlink's `parse_buffer` decodes every packet into a message object (a dozen Python
calls per byte run, a `struct.unpack`, a constructor that sets every field), whether
anyone reads it or not. flyer reads a handful of the vehicle's messages; the records
(tlog) and GCS forwarding need every packet, but only its raw bytes. So:

- `FrameParser` frames the bytes as pymavlink's robust parser does (a run of junk before
  a magic byte is one bad packet; a frame is cut by its length byte and consumed whole;
  a bad CRC or an unknown incompat flag is one bad packet; an id outside the dialect is
  one unknown packet, its CRC uncheckable), checks the CRC with its CRC extra
  (`flyer.link.fastpack.frame_crc`, in C) and, when the codec has a signing key, the
  signature with pymavlink's own `check_signature` and the same accept rules and
  counters as its `decode`.
- Every valid frame becomes a `LazyMessage`: its header (type, ids, seq) and raw bytes
  at once; its fields unpacked on the first read of one (then plain attributes), and
  pymavlink's own message object built only for anything else (`to_dict`, `str`, ...).
  A message nobody reads costs one small object.

tests/link/test_frames.py checks both against pymavlink's parser on random streams.
"""

from __future__ import annotations

import functools
import operator
from collections.abc import Callable
from typing import Any

from pymavlink.dialects.v20 import ardupilotmega as mavlink2

from flyer.link.fastpack import SIGNATURE_LEN, frame_crc

MAGIC_V1 = 0xFE
MAGIC_V2 = 0xFD
IFLAG_SIGNED = 0x01
_MAP = mavlink2.mavlink_map
# messages with text fields: pymavlink's constructor turns those into str (and keeps the
# raw bytes), so their fields are taken from its own object
_WITH_TEXT = frozenset(c for c in _MAP.values() if "char" in c.fieldtypes)


class LazyMessage:
    """A checked MAVLink packet; reads like pymavlink's message, decodes on first use."""

    # the fields go into __dict__ once unpacked, so later reads are plain attributes
    __slots__ = ("__dict__", "_cls", "_frame", "_link_id", "_msg", "_signed")

    def __init__(self, cls: type[mavlink2.MAVLink_message], frame: bytes, signed: bool) -> None:
        self._cls = cls
        self._frame = frame
        self._signed = signed
        self._link_id = frame[-13] if signed else None
        self._msg: mavlink2.MAVLink_message | None = None

    # the header, straight from the bytes
    def get_type(self) -> str:
        return self._cls.msgname

    def get_msgId(self) -> int:
        return self._cls.id

    def get_srcSystem(self) -> int:
        f = self._frame
        return f[5] if f[0] == MAGIC_V2 else f[3]

    def get_srcComponent(self) -> int:
        f = self._frame
        return f[6] if f[0] == MAGIC_V2 else f[4]

    def get_seq(self) -> int:
        f = self._frame
        return f[4] if f[0] == MAGIC_V2 else f[2]

    def get_msgbuf(self) -> bytes:
        """The packet as received, signature included (tlog, GCS forwarding)."""
        return self._frame

    def get_signed(self) -> bool:
        return self._signed

    def get_link_id(self) -> int | None:
        return self._link_id

    # everything else from pymavlink's own message object
    def decoded(self) -> mavlink2.MAVLink_message:
        msg = self._msg
        if msg is None:
            msg = self._msg = decode_payload(self._cls, self._frame, self._signed)
        return msg

    def __getattr__(self, name: str) -> Any:
        if name.startswith("__"):
            raise AttributeError(name)
        fields = self.__dict__
        if not fields:  # the first read of anything not in the header: unpack the fields
            cls = self._cls
            if cls in _WITH_TEXT:
                msg = self.decoded()
                fields.update((n, getattr(msg, n)) for n in cls.fieldnames)
            else:
                fields.update(zip(cls.fieldnames, decode_fields(cls, self._frame), strict=True))
            if name in fields:
                return fields[name]
        return getattr(self.decoded(), name)

    def __str__(self) -> str:
        return str(self.decoded())

    def __repr__(self) -> str:
        return f"<LazyMessage {self.decoded()}>"

    def __eq__(self, other: object) -> bool:
        if isinstance(other, LazyMessage):
            other = other.decoded()
        return self.decoded() == other

    __hash__ = None  # type: ignore[assignment]  # as pymavlink's messages (they define __eq__)

    def __getitem__(self, key: str) -> str:
        return self.decoded()[key]


@functools.cache
def _flat_getter(cls: type[mavlink2.MAVLink_message]) -> Callable[[tuple[Any, ...]], Any] | None:
    """For a message without arrays or text: the wire tuple -> fields in fieldnames order."""
    if any(n != 1 for n in cls.lengths) or "char" in cls.fieldtypes or len(cls.orders) < 2:
        return None  # (itemgetter of one index returns a value, not a tuple)
    return operator.itemgetter(*cls.orders)


def decode_fields(cls: type[mavlink2.MAVLink_message], frame: bytes) -> list[Any]:
    """The field values of a checked frame in `cls.fieldnames` order, as pymavlink's
    `MAVLink.decode` makes them (zero-padded payload, arrays as lists, strings stripped)."""
    v2 = frame[0] == MAGIC_V2
    hlen = 10 if v2 else 6
    sig_len = SIGNATURE_LEN if v2 and frame[2] & IFLAG_SIGNED else 0
    unpacker = cls.unpacker
    csize = unpacker.size
    payload = frame[hlen : len(frame) - 2 - sig_len]
    if len(payload) < csize:
        payload += bytes(csize - len(payload))  # MAVLink 2 trims trailing zeros
    t = unpacker.unpack(payload[:csize])
    flat = _flat_getter(cls)
    if flat is not None:  # no arrays, no text: one C call puts the wire order right
        return list(flat(t))
    orders, lengths = cls.orders, cls.lengths
    if sum(lengths) == len(lengths):
        fields: list[Any] = [t[o] for o in orders]
    else:
        fields = []
        for order in orders:
            n = lengths[order]
            tip = sum(lengths[:order])
            value = t[tip]
            fields.append(value if n == 1 or isinstance(value, bytes) else list(t[tip : tip + n]))
    for i, value in enumerate(fields):
        if isinstance(value, bytes):
            fields[i] = value.rstrip(b"\x00")
    return fields


def decode_payload(
    cls: type[mavlink2.MAVLink_message], frame: bytes, signed: bool
) -> mavlink2.MAVLink_message:
    """pymavlink's message object for a checked frame, as its `MAVLink.decode` builds it."""
    v2 = frame[0] == MAGIC_V2
    sig_len = SIGNATURE_LEN if v2 and frame[2] & IFLAG_SIGNED else 0
    msg = cls(*decode_fields(cls, frame))
    msg._signed = signed
    if signed:
        msg._link_id = frame[-13]
    buf = bytearray(frame)
    msg._msgbuf = buf
    msg._payload = buf[6 : len(buf) - 2 - sig_len]  # pymavlink's own slice, kept as is
    msg._crc = frame[len(frame) - sig_len - 2] | frame[len(frame) - sig_len - 1] << 8
    if v2:
        msgid = frame[7] | frame[8] << 8 | frame[9] << 16
        msg._header = mavlink2.MAVLink_header(msgid, frame[2], frame[3], frame[1], frame[4],
                                              frame[5], frame[6])  # fmt: skip
    else:
        msg._header = mavlink2.MAVLink_header(frame[5], 0, 0, frame[1], frame[2], frame[3],
                                              frame[4])  # fmt: skip
    return msg


class ParseResult:
    """What one `feed` found: the valid messages and the counted rejections."""

    __slots__ = ("bad", "messages", "unknown")

    def __init__(self) -> None:
        self.messages: list[LazyMessage] = []
        self.bad = 0  # junk runs, bad CRCs, bad incompat flags, rejected signatures
        self.unknown = 0  # ids outside the dialect


class FrameParser:
    """Frames and checks MAVLink 1 and 2 bytes for one codec (its signing state)."""

    __slots__ = ("_buf", "mav")

    def __init__(self, mav: mavlink2.MAVLink) -> None:
        self.mav = mav
        self._buf = b""

    @property
    def pending(self) -> int:
        """Bytes of an incomplete frame kept for the next `feed` (streams)."""
        return len(self._buf)

    def reset(self) -> None:
        self._buf = b""

    def feed(self, data: bytes, out: ParseResult | None = None) -> ParseResult:
        """Frames in `self`'s leftover + `data`; an incomplete one at the end is kept."""
        out = out if out is not None else ParseResult()
        buf = self._buf + data if self._buf else bytes(data)
        n = len(buf)
        i = 0
        mav = self.mav
        keyed = mav.signing.secret_key is not None
        while i < n:
            magic = buf[i]
            if magic != MAGIC_V2 and magic != MAGIC_V1:
                # junk up to the next magic byte: one bad packet, as pymavlink counts it
                j2, j1 = buf.find(b"\xfd", i), buf.find(b"\xfe", i)
                j = min(j for j in (j2, j1, n) if j >= 0)
                out.bad += 1
                i = j
                continue
            if n - i < 3:
                break
            plen = buf[i + 1]
            if magic == MAGIC_V2:
                iflags = buf[i + 2]
                flen = plen + 12 + (SIGNATURE_LEN if iflags & IFLAG_SIGNED else 0)
            else:
                iflags = 0
                flen = plen + 8
            if n - i < flen:
                break
            frame = buf[i : i + flen]
            i += flen
            if iflags & ~IFLAG_SIGNED:
                out.bad += 1  # a flag this MAVLink does not know: not a frame we can read
                continue
            if magic == MAGIC_V2:
                msgid = frame[7] | frame[8] << 8 | frame[9] << 16
                crc_end = 10 + plen
            else:
                msgid = frame[5]
                crc_end = 6 + plen
            cls = _MAP.get(msgid)
            if cls is None:
                out.unknown += 1
                continue
            if frame_crc(frame[1:crc_end], cls.crc_extra) != (
                frame[crc_end] | frame[crc_end + 1] << 8
            ):
                out.bad += 1
                continue
            signed = bool(iflags & IFLAG_SIGNED)
            if signed or keyed:
                ok = accept_signature(mav, frame, msgid, signed)
                if ok is None:
                    out.bad += 1
                    continue
                signed = ok
            out.messages.append(LazyMessage(cls, frame, signed))
        self._buf = buf[i:] if i < n else b""
        return out


def accept_signature(mav: mavlink2.MAVLink, frame: bytes, msgid: int, has_sig: bool) -> bool | None:
    """pymavlink's signature rules (`MAVLink.decode`) with its counters: None to reject,
    else whether the signature was good (pymavlink's `_signed`)."""
    signing = mav.signing
    if has_sig:
        signing.sig_count += 1
    if signing.secret_key is None:
        return False
    accept = False
    sig_ok = False
    if has_sig:
        v2 = frame[0] == MAGIC_V2
        sysid, compid = (frame[5], frame[6]) if v2 else (frame[3], frame[4])
        sig_ok = bool(mav.check_signature(bytearray(frame), sysid, compid))
        accept = sig_ok
        if sig_ok:
            signing.goodsig_count += 1
        else:
            signing.badsig_count += 1
        if not accept and signing.allow_unsigned_callback is not None:
            accept = bool(signing.allow_unsigned_callback(mav, msgid))
            if accept:
                signing.unsigned_count += 1
            else:
                signing.reject_count += 1
    elif signing.allow_unsigned_callback is not None:
        accept = bool(signing.allow_unsigned_callback(mav, msgid))
        if accept:
            signing.unsigned_count += 1
        else:
            signing.reject_count += 1
    return sig_ok if accept else None
