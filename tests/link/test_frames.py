"""The frame parser and lazy messages against pymavlink's own robust parser."""

import random

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from pymavlink.dialects.v20 import ardupilotmega as mav

from flyer.link.fastpack import frame_crc, pack_velocity_setpoint
from flyer.link.frames import FrameParser, LazyMessage

IDS = sorted(mav.mavlink_map)
V1_IDS = [i for i in IDS if i < 256]
UNKNOWN_ID = next(i for i in range(1000, 2**24) if i not in mav.mavlink_map)


def _v2(msgid: int, payload: bytes, seq: int, sysid: int, compid: int, crc_extra: int) -> bytes:
    body = bytes((len(payload), 0, 0, seq, sysid, compid, msgid & 0xFF, (msgid >> 8) & 0xFF,
                  msgid >> 16)) + payload  # fmt: skip
    crc = frame_crc(body, crc_extra)
    return b"\xfd" + body + bytes((crc & 0xFF, crc >> 8))


def _v1(msgid: int, payload: bytes, seq: int, sysid: int, compid: int, crc_extra: int) -> bytes:
    body = bytes((len(payload), seq, sysid, compid, msgid)) + payload
    crc = frame_crc(body, crc_extra)
    return b"\xfe" + body + bytes((crc & 0xFF, crc >> 8))


@st.composite
def chunks(draw):
    """One piece of a stream: a valid frame (v1 or v2, any message, random payload
    bytes), a corrupted one, an unknown id, a bad incompat flag, or junk."""
    kind = draw(st.sampled_from(["v2", "v2", "v2", "v1", "corrupt", "unknown", "flags", "junk"]))
    seq, sysid, compid = draw(st.integers(0, 255)), draw(st.integers(0, 255)), draw(
        st.integers(0, 255))
    if kind == "junk":
        return draw(st.binary(min_size=1, max_size=40))
    if kind == "unknown":
        return _v2(UNKNOWN_ID, draw(st.binary(max_size=20)), seq, sysid, compid, 0)
    msgid = draw(st.sampled_from(V1_IDS if kind == "v1" else IDS))
    cls = mav.mavlink_map[msgid]
    size = cls.unpacker.size
    payload = draw(st.binary(min_size=1, max_size=min(size + 3, 255)))
    if kind == "v1":
        return _v1(msgid, payload, seq, sysid, compid, cls.crc_extra)
    frame = bytearray(_v2(msgid, payload, seq, sysid, compid, cls.crc_extra))
    if kind == "corrupt":
        i = draw(st.integers(1, len(frame) - 1))
        frame[i] ^= draw(st.integers(1, 255))
    elif kind == "flags":
        frame[2] = draw(st.integers(2, 255)) & ~1
        crc = frame_crc(bytes(frame[1:-2]), cls.crc_extra)
        frame[-2:] = bytes((crc & 0xFF, crc >> 8))
    return bytes(frame)


def _view(msg) -> tuple:
    """What a reader of a message sees: header, bytes, fields (NaN-safe)."""
    d = msg.to_dict()
    return (msg.get_type(), msg.get_msgId(), msg.get_srcSystem(), msg.get_srcComponent(),
            msg.get_seq(), bytes(msg.get_msgbuf()), msg.get_signed(), msg.get_link_id(),
            msg.get_crc(), bytes(msg.get_payload()), repr(sorted(d.items())),
            repr([getattr(msg, n) for n in msg.get_fieldnames()]))  # fmt: skip


def _pymavlink(stream_parts: list[bytes]) -> tuple[list, int, int, int]:
    ref = mav.MAVLink(None)
    ref.robust_parsing = True
    good, bad, unknown = [], 0, 0
    for part in stream_parts:
        for m in ref.parse_buffer(part) or []:
            if m.get_type() == "BAD_DATA":
                bad += 1
            elif isinstance(m, mav.MAVLink_unknown):
                unknown += 1
            else:
                good.append(_view(m))
    return good, bad, unknown, ref.buf_len()


def _ours(stream_parts: list[bytes]) -> tuple[list, int, int, int]:
    parser = FrameParser(mav.MAVLink(None))
    good, bad, unknown = [], 0, 0
    for part in stream_parts:
        r = parser.feed(part)
        good += [_view(m) for m in r.messages]
        bad += r.bad
        unknown += r.unknown
    return good, bad, unknown, parser.pending


@settings(max_examples=300, deadline=None)
@given(parts=st.lists(chunks(), max_size=12), cuts=st.lists(st.integers(0, 2000), max_size=6))
def test_a_stream_reads_as_pymavlink_reads_it(parts, cuts):
    stream = b"".join(parts)
    points = sorted({min(c, len(stream)) for c in cuts})
    pieces = [stream[a:b] for a, b in zip([0, *points], [*points, len(stream)], strict=True)]
    ours, ref = _ours(pieces), _pymavlink(pieces)
    assert ours[0] == ref[0]  # the same messages, the same fields, the same raw bytes
    assert ours[1:] == ref[1:]  # the same bad / unknown counts, the same bytes left over


def _signed_codec(key: bytes | None, allow_radio: bool = True) -> mav.MAVLink:
    c = mav.MAVLink(None, srcSystem=1, srcComponent=1)
    c.robust_parsing = True
    if key is not None:
        c.signing.secret_key = key
        c.signing.timestamp = 20_000_000
        if allow_radio:
            c.signing.allow_unsigned_callback = (
                lambda _c, msgid: msgid == mav.MAVLINK_MSG_ID_RADIO_STATUS)
    return c


@settings(max_examples=150, deadline=None)
@given(seed=st.integers(0, 2**32 - 1), n=st.integers(1, 25))
def test_signed_packets_are_accepted_and_rejected_as_pymavlink_does(seed, n):
    rnd = random.Random(seed)
    key, other = bytes(rnd.randrange(256) for _ in range(32)), b"\x07" * 32
    sender = mav.MAVLink(None, srcSystem=1, srcComponent=1)
    sender.signing.secret_key, sender.signing.sign_outgoing = key, True
    sender.signing.timestamp = rnd.randrange(0, 30_000_000)  # some too old for a new stream
    stray = mav.MAVLink(None, srcSystem=1, srcComponent=1)
    stray.signing.secret_key, stray.signing.sign_outgoing = other, True
    plain = mav.MAVLink(None, srcSystem=51, srcComponent=68)
    sent: list[bytes] = []
    for _ in range(n):
        what = rnd.choice(["signed", "signed", "replay", "wrong_key", "unsigned", "radio"])
        if what == "replay" and sent:
            sent.append(rnd.choice(sent))
        elif what == "wrong_key":
            sent.append(stray.heartbeat_encode(2, 3, 0, 4, 3).pack(stray))
        elif what == "unsigned":
            sent.append(plain.heartbeat_encode(2, 3, 0, 4, 3).pack(plain))
        elif what == "radio":
            sent.append(plain.radio_status_encode(200, 190, 90, 20, 25, 0, 0).pack(plain))
        else:
            sent.append(sender.attitude_encode(rnd.randrange(2**32), 0.1, 0.2, 0.3, 0, 0, 0
                                               ).pack(sender))  # fmt: skip
            sender.seq = (sender.seq + 1) % 256
    ref, fast = _signed_codec(key), _signed_codec(key)
    want = [_view(m) for d in sent for m in ref.parse_buffer(d) or []
            if m.get_type() != "BAD_DATA"]  # fmt: skip
    parser = FrameParser(fast)
    got = [_view(m) for d in sent for m in parser.feed(d).messages]
    assert got == want
    for name in ("sig_count", "badsig_count", "goodsig_count", "unsigned_count",
                 "reject_count", "timestamp", "stream_timestamps"):  # fmt: skip
        assert getattr(fast.signing, name) == getattr(ref.signing, name), name


def test_a_setpoint_we_sign_is_read_back_signed_and_a_forged_one_is_not():
    key = b"\x11" * 32
    sender = mav.MAVLink(None, srcSystem=255, srcComponent=190)
    sender.signing.secret_key, sender.signing.sign_outgoing = key, True
    sender.signing.timestamp = 20_000_000
    frame = pack_velocity_setpoint(sender, 7, 1, 1, 8, 1479, 8.4, 8.5, -1.0, 0.47)
    forged = frame[:-1] + bytes((frame[-1] ^ 1,))
    receiver = _signed_codec(key)
    got = FrameParser(receiver).feed(frame + forged)
    assert [m.get_type() for m in got.messages] == ["SET_POSITION_TARGET_LOCAL_NED"]
    assert got.messages[0].get_signed() and got.messages[0].vx == pytest.approx(8.4)
    assert got.bad == 1 and receiver.signing.badsig_count == 1


def test_a_message_nobody_reads_is_never_decoded_but_keeps_its_bytes():
    codec = mav.MAVLink(None, srcSystem=1, srcComponent=1)
    frame = codec.gps_raw_int_encode(1, 3, 465191000, 65668000, 425000, 100, 100, 0, 0, 10
                                     ).pack(codec)  # fmt: skip
    (msg,) = FrameParser(mav.MAVLink(None)).feed(frame).messages
    assert isinstance(msg, LazyMessage)
    assert msg.get_type() == "GPS_RAW_INT" and msg.get_srcSystem() == 1
    assert msg.get_msgbuf() == frame  # what the tlog and the GCS get
    assert not msg.__dict__ and msg._msg is None  # not decoded: nobody read a field
    assert msg.lat == 465191000 and msg.satellites_visible == 10  # unpacked on first read
    assert msg._msg is None  # the fields alone: no pymavlink object yet
    assert msg.to_dict()["lat"] == 465191000 and msg._msg is not None  # built on demand
