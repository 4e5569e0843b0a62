"""MAVLink 2 frames packed and checked without pymavlink's per-call machinery.

pymavlink's `msg.pack(mav)` builds a message object, a header object, several
bytearrays and `struct.pack` calls per packet. For the one message flyer sends at
every tick (SET_POSITION_TARGET_LOCAL_NED) `FastPacker` does the same work with one
precompiled `struct.Struct` for header + payload, the message's CRC extra, the codec's
sequence number and, when signing is on, the codec's signing state (pymavlink's
`MAVLinkSigning`: link id, timestamp, key), so both paths can be mixed on one codec.
tests/link/test_fastpack.py checks the bytes against pymavlink's own pack, byte for byte.

`x25_crc` is MAVLink's CRC-16/MCRF4XX (checksum.h of the C library) computed in C by
the standard library: `binascii.crc_hqx` is the same polynomial (0x1021) unreflected,
so the reflected CRC is crc_hqx over bit-reversed bytes, bit-reversed back.
"""

from __future__ import annotations

import binascii
import functools
import hashlib
import operator
import struct
from typing import Any

from pymavlink.dialects.v20 import ardupilotmega as mavlink2

MAGIC_V2 = 0xFD
IFLAG_SIGNED = 0x01
HEADER_LEN_V2 = 10
SIGNATURE_LEN = 13  # link id (1), timestamp (6), signature (6)

_REVERSE_BITS = bytes(int(f"{b:08b}"[::-1], 2) for b in range(256))
_crc_hqx = binascii.crc_hqx


def _reverse16(value: int) -> int:
    return (_REVERSE_BITS[value & 0xFF] << 8) | _REVERSE_BITS[value >> 8]


def x25_crc(data: bytes | bytearray | memoryview, crc: int = 0xFFFF) -> int:
    """CRC-16/MCRF4XX of `data`, continuing from `crc` (0xFFFF to start), as MAVLink."""
    return _reverse16(_crc_hqx(bytes(data).translate(_REVERSE_BITS), _reverse16(crc)))


def frame_crc(crc_body: bytes, crc_extra: int) -> int:
    """A frame's checksum: the bytes after the magic up to the CRC, then the CRC extra."""
    state = _crc_hqx(crc_body.translate(_REVERSE_BITS), 0xFFFF)
    return _reverse16(_crc_hqx(_REVERSE_BITS[crc_extra : crc_extra + 1], state))


class FastPacker:
    """Packs one message type to MAVLink 2 bytes from its fields in wire order.

    Only messages without array or string fields: their payload is one flat struct
    (SET_POSITION_TARGET_LOCAL_NED, GIMBAL_MANAGER_SET_PITCHYAW, ...).
    """

    __slots__ = ("crc_extra", "fields", "msgid", "payload_len", "struct")

    def __init__(self, msg_class: type[mavlink2.MAVLink_message]) -> None:
        if any(n != 1 for n in msg_class.lengths) or "char" in msg_class.fieldtypes:
            raise ValueError(f"{msg_class.msgname}: arrays and strings are not packed here")
        self.msgid = int(msg_class.id)
        self.crc_extra = int(msg_class.crc_extra)
        fmt = msg_class.unpacker.format
        fmt = fmt if isinstance(fmt, str) else fmt.decode()
        # header (magic, len, incompat, compat, seq, sysid, compid, msgid 24 bits) + payload
        self.struct = struct.Struct("<BBBBBBBHB" + fmt.lstrip("<"))
        self.payload_len = msg_class.unpacker.size
        names = list(msg_class.ordered_fieldnames)  # wire order, extensions last
        self.fields = operator.attrgetter(*names) if len(names) > 1 else (
            lambda msg, _n=names[0]: (getattr(msg, _n),))

    def pack_message(self, mav: mavlink2.MAVLink, msg: mavlink2.MAVLink_message) -> bytes:
        """`msg.pack(mav)`'s bytes (this packer's message type), without its machinery."""
        return self.pack(mav, *self.fields(msg))

    def pack(self, mav: mavlink2.MAVLink, *wire_fields: Any) -> bytes:
        """The frame, with `mav`'s sequence number and signing (as `msg.pack(mav)`).

        Like pymavlink's pack it does not advance `mav.seq` (the sender does, once the
        bytes left) and it advances the signing timestamp. Raises struct.error for a
        value outside its field's wire range, as pymavlink does.
        """
        signing = mav.signing
        signed = signing.sign_outgoing
        msgid = self.msgid
        frame = self.struct.pack(
            MAGIC_V2, self.payload_len, IFLAG_SIGNED if signed else 0, 0, mav.seq,
            mav.srcSystem, mav.srcComponent, msgid & 0xFFFF, msgid >> 16, *wire_fields,
        )  # fmt: skip
        # MAVLink 2 drops the payload's trailing zeros (at least one byte stays)
        end = len(frame)
        while end > HEADER_LEN_V2 + 1 and frame[end - 1] == 0:
            end -= 1
        if end != len(frame):
            plen = end - HEADER_LEN_V2
            frame = frame[:1] + bytes((plen,)) + frame[2:end]
        crc = frame_crc(frame[1:], self.crc_extra)
        frame += bytes((crc & 0xFF, crc >> 8))
        if signed:
            frame = sign(frame, signing)
        return frame


def sign(frame: bytes, signing: mavlink2.MAVLinkSigning) -> bytes:
    """The signature block appended as pymavlink's `sign_packet` does (and its timestamp
    advanced): link id, 48-bit timestamp, the first 6 bytes of SHA-256(key + frame)."""
    key = signing.secret_key
    assert key is not None, "sign_outgoing without a secret key"
    frame += struct.pack("<BQ", signing.link_id, signing.timestamp)[:7]
    frame += hashlib.sha256(key + frame).digest()[:6]
    signing.timestamp += 1
    return frame


@functools.cache
def packer_for(msg_class: type[mavlink2.MAVLink_message]) -> FastPacker | None:
    """The packer of a flat message type (made once), None for one with arrays or strings
    (pymavlink packs those)."""
    try:
        return FastPacker(msg_class)
    except ValueError:
        return None


SETPOINT_LOCAL_NED = FastPacker(mavlink2.MAVLink_set_position_target_local_ned_message)


def pack_velocity_setpoint(
    mav: mavlink2.MAVLink, time_boot_ms: int, target_system: int, target_component: int,
    frame: int, type_mask: int, vx_mps: float, vy_mps: float, vz_down_mps: float,
    yaw_rate_rps: float,
) -> bytes:  # fmt: skip
    """SET_POSITION_TARGET_LOCAL_NED with velocity and yaw rate set, the rest zero."""
    # wire order: time_boot_ms, x y z, vx vy vz, afx afy afz, yaw, yaw_rate, type_mask,
    # target_system, target_component, coordinate_frame
    return SETPOINT_LOCAL_NED.pack(
        mav, time_boot_ms, 0.0, 0.0, 0.0, vx_mps, vy_mps, vz_down_mps, 0.0, 0.0, 0.0,
        0.0, yaw_rate_rps, type_mask, target_system, target_component, frame,
    )  # fmt: skip
