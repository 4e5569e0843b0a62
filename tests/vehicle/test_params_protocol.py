"""The parameter-protocol client: codec, names, types, echoes, retries (no sockets here;
tests/vehicle/test_params_sim.py flies it against the simulated vehicle over loopback)."""

import asyncio
import math
import struct

import pytest
from hypothesis import given
from hypothesis import strategies as st
from pymavlink.dialects.v20 import ardupilotmega as mav

from flyer.vehicle.params import (
    ParamClient,
    SetOutcome,
    decode_name,
    decode_value,
    encode_name,
    encode_value,
    same_value,
)

INT_TYPES = {
    mav.MAV_PARAM_TYPE_UINT8: (0, 255),
    mav.MAV_PARAM_TYPE_INT8: (-128, 127),
    mav.MAV_PARAM_TYPE_UINT16: (0, 65535),
    mav.MAV_PARAM_TYPE_INT16: (-32768, 32767),
    mav.MAV_PARAM_TYPE_UINT32: (0, 2**32 - 1),
    mav.MAV_PARAM_TYPE_INT32: (-(2**31), 2**31 - 1),
}


def _wire(msg):
    """Through pymavlink's pack and parse, as on a real link."""
    tx = mav.MAVLink(None, 1, 1)
    rx = mav.MAVLink(None, 255, 190)
    (out,) = rx.parse_buffer(msg.pack(tx))
    return out


def test_px4_integer_bytes_decode_by_param_type():
    # PX4 packs an INT32 1 into the float's bytes: the float 1.4e-45, not 1.0
    raw = struct.unpack("<f", struct.pack("<i", 1))[0]
    assert raw != 1.0
    assert decode_value(raw, mav.MAV_PARAM_TYPE_INT32, bytewise=True) == 1.0
    # ArduPilot casts: the float is the value
    assert decode_value(1.0, mav.MAV_PARAM_TYPE_REAL32, bytewise=False) == 1.0
    assert decode_value(4500.0, mav.MAV_PARAM_TYPE_INT16, bytewise=False) == 4500.0


@pytest.mark.parametrize("param_type", sorted(INT_TYPES))
@pytest.mark.parametrize("where", ["low", "minus_one", "zero", "high"])
def test_bytewise_integers_survive_the_wire(param_type, where):
    low, high = INT_TYPES[param_type]
    value = {"low": low, "zero": 0, "high": high, "minus_one": max(low, -1)}[where]
    wire = encode_value(float(value), param_type, bytewise=True)
    msg = _wire(mav.MAVLink_param_value_message(b"X", wire, param_type, 1, 0))
    assert decode_value(msg.param_value, param_type, bytewise=True) == value


@given(st.integers(-(2**31), 2**31 - 1))
def test_any_int32_round_trips_bytewise_or_is_refused(value):
    t = mav.MAV_PARAM_TYPE_INT32
    bits = struct.pack("<i", value)
    (as_uint,) = struct.unpack("<I", bits)
    snan = (as_uint & 0x7F800000) == 0x7F800000 and not as_uint & 0x00400000 and as_uint & 0x3FFFFF
    if snan:  # a double cannot hold a float32 signalling NaN: refused, never corrupted
        with pytest.raises(ValueError, match="cannot travel"):
            encode_value(float(value), t, True)
    else:
        assert decode_value(encode_value(float(value), t, True), t, True) == value


@pytest.mark.parametrize("value", [-4194305, -8388607, 2139095041])
def test_signalling_nan_patterns_are_refused(value):
    with pytest.raises(ValueError):
        encode_value(float(value), mav.MAV_PARAM_TYPE_INT32, True)


def test_an_integer_type_refuses_what_it_cannot_hold():
    with pytest.raises(ValueError, match="not an integer"):
        encode_value(1.5, mav.MAV_PARAM_TYPE_INT32, bytewise=True)
    with pytest.raises(ValueError, match="does not fit"):
        encode_value(256.0, mav.MAV_PARAM_TYPE_UINT8, bytewise=True)


def test_names_up_to_16_characters_with_and_without_the_nul():
    sixteen = "ABCDEFGHIJKLMNOP"
    msg = mav.MAVLink_param_value_message(encode_name(sixteen), 1, 9, 1, 0)
    assert _wire(msg).param_id == sixteen
    assert decode_name(b"WPNAV_SPEED\x00\x00\x00\x00\x00") == "WPNAV_SPEED"
    assert decode_name(sixteen.encode()) == sixteen
    with pytest.raises(ValueError, match="16"):
        encode_name(sixteen + "Q")
    with pytest.raises(ValueError):
        encode_name("")


def test_float32_tolerance_of_an_echo():
    t = mav.MAV_PARAM_TYPE_REAL32
    f32 = struct.unpack("<f", struct.pack("<f", 0.1))[0]
    assert f32 != 0.1 and same_value(f32, 0.1, t)
    assert same_value(800.0, 800, t)
    assert not same_value(250.0, 800.0, t)
    assert not same_value(800.0001, 800.0, mav.MAV_PARAM_TYPE_INT32)  # integers: exact


class FakeVehicle:
    """Answers the client's messages like ArduPilot's GCS_Param.cpp: unknown names get
    nothing, a set of a refused name echoes the old value."""

    def __init__(self, params, *, refuse=(), drop_first=0, bytewise=False, types=None):
        self.params = dict(params)
        self.types = types or {}
        self.refuse = set(refuse)
        self.drop = drop_first
        self.bytewise = bytewise
        self.received = []
        self.client = None

    def send(self, msg):
        self.received.append(msg)
        if self.drop > 0:
            self.drop -= 1
            return True
        asyncio.get_running_loop().call_soon(self._answer, msg)
        return True

    def _value(self, name):
        names = list(self.params)
        t = self.types.get(name, mav.MAV_PARAM_TYPE_REAL32)
        v = encode_value(self.params[name], t, self.bytewise)
        return mav.MAVLink_param_value_message(
            name.encode(), v, t, len(names), names.index(name))

    def _answer(self, msg):
        kind = msg.get_type()
        name = decode_name(getattr(msg, "param_id", b""))
        if kind == "PARAM_REQUEST_READ":
            if msg.param_index >= 0:
                name = list(self.params)[msg.param_index]
            if name in self.params:
                self._deliver(self._value(name))
        elif kind == "PARAM_SET" and name in self.params:
            if name not in self.refuse:
                t = self.types.get(name, mav.MAV_PARAM_TYPE_REAL32)
                self.params[name] = decode_value(msg.param_value, t, self.bytewise)
            self._deliver(self._value(name))
        elif kind == "PARAM_REQUEST_LIST":
            for n in self.params:
                self._deliver(self._value(n))

    def _deliver(self, msg):
        self.client.on_param_value(_wire(msg), 0.0)


def _client(vehicle, **kw):
    c = ParamClient(vehicle.send, 1, 1, timeout_s=0.05, **kw)
    vehicle.client = c
    return c


async def test_set_is_acknowledged_by_its_echo():
    v = FakeVehicle({"WPNAV_ACCEL": 250.0})
    c = _client(v)
    r = await c.set("WPNAV_ACCEL", 800)
    assert r.outcome == SetOutcome.OK and r.value == 800.0 and r.tries == 1
    assert v.params["WPNAV_ACCEL"] == 800.0
    sets = [m for m in v.received if m.get_type() == "PARAM_SET"]
    assert len(sets) == 1 and sets[0].param_type == mav.MAV_PARAM_TYPE_REAL32


async def test_a_refused_value_is_a_refusal_with_what_it_holds():
    v = FakeVehicle({"ANGLE_MAX": 3000.0}, refuse={"ANGLE_MAX"})
    r = await _client(v, retries=2).set("ANGLE_MAX", 4500)
    assert r.outcome == SetOutcome.REFUSED and r.value == 3000.0 and r.tries == 3


async def test_an_unknown_name_is_no_answer_after_every_retry():
    v = FakeVehicle({})
    c = _client(v, retries=2)
    assert await c.read("NO_SUCH_PARAM") is None
    r = await c.set("NO_SUCH_PARAM", 1)
    assert r.outcome == SetOutcome.NO_ANSWER and r.tries == 3
    assert [m.get_type() for m in v.received].count("PARAM_REQUEST_READ") == 3
    assert [m.get_type() for m in v.received].count("PARAM_SET") == 3


async def test_a_lost_request_is_retried():
    v = FakeVehicle({"GUID_TIMEOUT": 3.0}, drop_first=2)
    c = _client(v, retries=2)
    pv = await c.read("GUID_TIMEOUT")
    assert pv is not None and pv.value == 3.0
    assert c.counters.retries == 2


async def test_px4_set_keeps_the_integer_type_and_its_bytes():
    t = mav.MAV_PARAM_TYPE_INT32
    v = FakeVehicle({"COM_OF_LOSS_T": 1.0, "MAV_SYS_ID": 1.0}, bytewise=True,
                    types={"MAV_SYS_ID": t})
    c = _client(v, bytewise=True)
    pv = await c.read("MAV_SYS_ID")
    assert pv.param_type == t and pv.value == 1.0
    r = await c.set("MAV_SYS_ID", 7)  # the type seen in the read
    assert r.outcome == SetOutcome.OK and v.params["MAV_SYS_ID"] == 7.0
    (sent,) = [m for m in v.received if m.get_type() == "PARAM_SET"]
    assert sent.param_type == t
    assert struct.unpack("<i", struct.pack("<f", sent.param_value))[0] == 7


async def test_read_all_lists_every_parameter():
    v = FakeVehicle({f"P{i}": float(i) for i in range(20)})
    got = await _client(v).read_all(quiet_s=0.05, timeout_s=2)
    assert {n: p.value for n, p in got.items()} == v.params


async def test_concurrent_reads_each_get_their_own_answer():
    v = FakeVehicle({"A": 1.0, "B": 2.0, "C": 3.0})
    c = _client(v)
    got = await asyncio.gather(c.read("A"), c.read("B"), c.read("C"), c.read("A"))
    assert [p.value for p in got] == [1.0, 2.0, 3.0, 1.0]


def test_hostile_param_values_are_counted_not_raised():
    c = ParamClient(lambda m: True, 1, 1)
    other = mav.MAVLink_param_value_message(b"X", 1.0, 9, 1, 0)
    other._header = mav.MAVLink_header(other.id, srcSystem=1, srcComponent=154)
    c.on_param_value(other, 0.0)  # a gimbal's parameter: not the autopilot's
    assert c.values == {}
    bad = mav.MAVLink_param_value_message(b"\x00", 1.0, 9, 1, 0)
    bad._header = mav.MAVLink_header(bad.id, srcSystem=1, srcComponent=1)
    c.on_param_value(bad, 0.0)
    weird = mav.MAVLink_param_value_message(b"A B", math.nan, 200, 1, 0)
    weird._header = mav.MAVLink_header(weird.id, srcSystem=1, srcComponent=1)
    c.on_param_value(weird, 0.0)
    assert c.counters.rejected == 2 and c.values == {}


class LossyVehicle(FakeVehicle):
    """Loses each request or answer with probability `loss` (seeded)."""

    def __init__(self, params, loss, seed=1):
        super().__init__(params)
        import random

        self.rng = random.Random(seed)
        self.loss = loss

    def send(self, msg):
        self.received.append(msg)
        if self.rng.random() >= self.loss:
            asyncio.get_running_loop().call_soon(self._answer, msg)
        return True

    def _deliver(self, msg):
        if self.rng.random() >= self.loss:
            super()._deliver(msg)


async def test_a_lossy_link_gets_more_tries_not_false_unknowns():
    names = {f"PARAM_{i}": float(i) for i in range(12)}
    v = LossyVehicle(names, loss=0.5)  # a round trip succeeds 1 time in 4
    c = ParamClient(v.send, 1, 1, timeout_s=0.02, link_loss=lambda: 0.5)
    v.client = c
    assert c.tries_for() == 25  # 0.75 ** 25 < 1e-3 < 0.75 ** 24
    got = await asyncio.gather(*(c.read(n) for n in names))
    assert all(p is not None for p in got)  # 3 tries each would miss about 5 of the 12
    assert c.counters.retries > 12
    # a clean link: 3 tries, and the unknown name is said after them
    clean = FakeVehicle(names)
    c2 = _client(clean, link_loss=lambda: 0.0)
    await asyncio.gather(*(c2.read(n) for n in names))
    assert c2.tries_for() == 3
    assert await c2.read("NOT_THERE") is None and c2.tries_sent("NOT_THERE") == 3


def test_a_flood_of_names_is_bounded():
    from flyer.vehicle import params as p

    c = ParamClient(lambda m: True, 1, 0)
    for i in range(p.MAX_VALUES + 100):
        msg = mav.MAVLink_param_value_message(f"N{i}".encode(), 1.0, 9, 65535, i)
        c.on_param_value(_wire(msg), 0.0)
    assert len(c.values) == p.MAX_VALUES and c.counters.rejected == 100
