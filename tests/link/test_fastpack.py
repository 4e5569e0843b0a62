"""The fast pack against pymavlink's own pack, byte for byte (signed packets too)."""

import struct

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from pymavlink.dialects.v20 import ardupilotmega as mav

from flyer.link.fastpack import FastPacker, pack_velocity_setpoint, packer_for, x25_crc

u8 = st.integers(0, 255)
f32 = st.floats(width=32, allow_nan=True, allow_infinity=True)
INT_RANGES = {
    "uint8_t": (0, 2**8 - 1), "int8_t": (-(2**7), 2**7 - 1),
    "uint16_t": (0, 2**16 - 1), "int16_t": (-(2**15), 2**15 - 1),
    "uint32_t": (0, 2**32 - 1), "int32_t": (-(2**31), 2**31 - 1),
    "uint64_t": (0, 2**64 - 1), "int64_t": (-(2**63), 2**63 - 1),
}  # fmt: skip
FLAT = sorted(
    (c for c in mav.mavlink_map.values()
     if all(n == 1 for n in c.lengths) and "char" not in c.fieldtypes),
    key=lambda c: c.id,
)  # fmt: skip


@st.composite
def codec_states(draw):
    """Two codecs in the same state (sequence, ids, signing): pymavlink's and ours."""
    seq, sysid, compid = draw(u8), draw(u8), draw(u8)
    signing = draw(st.booleans())
    key = draw(st.binary(min_size=32, max_size=32))
    link_id, ts = draw(u8), draw(st.integers(0, 2**48 - 1))
    pair = []
    for _ in range(2):
        c = mav.MAVLink(None, srcSystem=sysid, srcComponent=compid)
        c.seq = seq
        if signing:
            c.signing.secret_key = key
            c.signing.link_id = link_id
            c.signing.timestamp = ts
            c.signing.sign_outgoing = True
        pair.append(c)
    return pair


def _field(fieldtype: str):
    if fieldtype in INT_RANGES:
        lo, hi = INT_RANGES[fieldtype]
        return st.integers(lo, hi)
    if fieldtype == "double":
        return st.floats(allow_nan=True, allow_infinity=True)
    return f32


@settings(max_examples=400, deadline=None)
@given(
    codecs=codec_states(),
    t_ms=st.integers(0, 2**32 - 1), target=u8, component=u8, frame=u8,
    type_mask=st.integers(0, 2**16 - 1), vx=f32, vy=f32, vz=f32, yaw_rate=f32,
    zero_tail=st.booleans(),
)  # fmt: skip
def test_the_setpoint_is_pymavlinks_bytes(codecs, t_ms, target, component, frame, type_mask,
                                           vx, vy, vz, yaw_rate, zero_tail):
    ref, fast = codecs
    if zero_tail:  # the payload's trailing zeros are trimmed: exercise it
        target = component = frame = 0
    want = ref.set_position_target_local_ned_encode(
        t_ms, target, component, frame, type_mask, 0, 0, 0, vx, vy, vz, 0, 0, 0, 0, yaw_rate
    ).pack(ref)
    got = pack_velocity_setpoint(fast, t_ms, target, component, frame, type_mask, vx, vy, vz,
                                 yaw_rate)  # fmt: skip
    assert got == want
    assert fast.signing.timestamp == ref.signing.timestamp  # advanced alike when signing
    assert fast.seq == ref.seq  # pack never advances it: the sender does


@settings(max_examples=300, deadline=None)
@given(data=st.data(), codecs=codec_states())
def test_any_flat_message_is_pymavlinks_bytes(data, codecs):
    cls = data.draw(st.sampled_from(FLAT))
    values = [data.draw(_field(t)) for t in cls.fieldtypes]
    ref, fast = codecs
    want = cls(*values).pack(ref)
    by_name = dict(zip(cls.fieldnames, values, strict=True))
    got = FastPacker(cls).pack(fast, *[by_name[n] for n in cls.ordered_fieldnames])
    assert got == want
    # and pymavlink reads it back as the same message
    back = mav.MAVLink(None)
    if ref.signing.sign_outgoing:
        back.signing.secret_key = ref.signing.secret_key
    msgs = back.parse_buffer(got)
    assert msgs is not None and [m.get_type() for m in msgs] == [cls.msgname]


@settings(max_examples=300, deadline=None)
@given(data=st.data(), codecs=codec_states())
def test_any_flat_message_object_is_pymavlinks_bytes(data, codecs):
    """What MavlinkEndpoint.send writes for a message object (the gimbal's, the heartbeat,
    TIMESYNC, COMMAND_LONG): packer_for(type).pack_message is msg.pack(mav)."""
    cls = data.draw(st.sampled_from(FLAT))
    values = [data.draw(_field(t)) for t in cls.fieldtypes]
    ref, fast = codecs
    want = cls(*values).pack(ref)
    packer = packer_for(cls)
    assert packer is not None and packer_for(cls) is packer  # made once
    assert packer.pack_message(fast, cls(*values)) == want
    assert fast.signing.timestamp == ref.signing.timestamp


def test_no_packer_for_messages_with_arrays_or_text():
    assert packer_for(mav.MAVLink_statustext_message) is None
    assert packer_for(mav.MAVLink_param_set_message) is None


@given(st.binary(max_size=300), st.integers(0, 0xFFFF))
def test_the_crc_is_mavlinks(data, start):
    ref = mav._x25crc_slow()
    ref.crc = start
    ref.accumulate(data)
    assert x25_crc(data, start) == ref.crc


def test_out_of_range_fields_fail_like_pymavlink():
    c = mav.MAVLink(None, srcSystem=255, srcComponent=190)
    with pytest.raises(struct.error):
        c.set_position_target_local_ned_encode(0, 256, 1, 8, 1479, 0, 0, 0, 1, 2, 3, 0, 0, 0, 0, 0
                                               ).pack(c)  # fmt: skip
    with pytest.raises(struct.error):
        pack_velocity_setpoint(c, 0, 256, 1, 8, 1479, 1.0, 2.0, 3.0, 0.0)
    with pytest.raises(struct.error):
        pack_velocity_setpoint(c, -1, 1, 1, 8, 1479, 1.0, 2.0, 3.0, 0.0)


def test_messages_with_arrays_or_text_are_refused():
    with pytest.raises(ValueError, match="STATUSTEXT"):
        FastPacker(mav.MAVLink_statustext_message)
