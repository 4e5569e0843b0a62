"""A hostile MAVLink vehicle on loopback, for tests/safety/test_safety_hostile.py.

`HostilePeer` is system 1 on a plain UDP socket on 127.0.0.1, with pymavlink's dialect as
a sans-IO codec. It first behaves like ArduCopter flying in GUIDED (heartbeat, HOME_POSITION,
EXTENDED_SYS_STATE in air, ATTITUDE / LOCAL_POSITION_NED / GLOBAL_POSITION_INT / VFR_HUD at
30 Hz of one vehicle circling at 5 m/s), answers COMMAND_LONG and TIMESYNC, and records every
SET_POSITION_TARGET_LOCAL_NED and GIMBAL_MANAGER_SET_PITCHYAW flyer sends. Given a junk
list (`make_junk`) it sends it, flow-controlled on flyer's socket queue, while it keeps
behaving.

Every junk message carries a verdict of what a plausibility gate must do with it:
MUST_REJECT, MUST_ACCEPT, or MAY_REJECT (nonsense only in a field flyer does not read,
which it may ignore). The bounds of the verdicts are the physical ones of issue 12 (non-finite,
attitude beyond +-pi, speeds beyond 100 m/s, beyond vehicle.max_range_m from home, jumps),
with values redrawn where they would fall near a bound, so the verdict never depends on
flyer's exact thresholds.
"""

from __future__ import annotations

import math
import random
import select
import socket
import struct
import threading
import time
from collections import Counter
from dataclasses import dataclass, field
from typing import Any

from pymavlink.dialects.v20 import ardupilotmega as mav

MUST_REJECT, MUST_ACCEPT, MAY_REJECT = "must_reject", "must_accept", "may_reject"
EVIL_FLOATS = (math.nan, math.inf, -math.inf, 1e38, -1e38)
# The fields flyer's session reads of each gated message (flyer/vehicle/session.py).
READ_FIELDS = {
    "ATTITUDE": ("roll", "pitch", "yaw", "yawspeed"),
    "LOCAL_POSITION_NED": ("vx", "vy", "vz"),
    "VFR_HUD": ("groundspeed",),
}
GATED = (*READ_FIELDS, "GLOBAL_POSITION_INT", "HOME_POSITION", "EXTENDED_SYS_STATE")
# Messages that change what flyer believes of the vehicle's mode, arming and landed state:
# a random one is followed in the same datagram by the vehicle's real state again, so the
# tick never sees it and the verdict of a random HOME_POSITION (refused in flight) holds.
STATEFUL = ("HEARTBEAT", "EXTENDED_SYS_STATE")
HOME_LAT_E7, HOME_LON_E7 = 465_191_000, 65_668_000  # EPFL, as configs/sim.yaml
LATLON_TO_M = 0.011131884502145034  # m per 1e-7 deg (ArduPilot AP_Common/Location.h)
CIRCLE_R_M, CIRCLE_E_M, SPEED_MPS, ALT_M = 40.0, 60.0, 5.0, 25.0
BASE_MODE = (mav.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED | mav.MAV_MODE_FLAG_STABILIZE_ENABLED
             | mav.MAV_MODE_FLAG_GUIDED_ENABLED | mav.MAV_MODE_FLAG_MANUAL_INPUT_ENABLED
             | mav.MAV_MODE_FLAG_SAFETY_ARMED)  # fmt: skip  (217: ArduCopter armed)
GUIDED = 4

_INT_RANGES = {
    "int8_t": (-(2**7), 2**7 - 1), "uint8_t": (0, 2**8 - 1),
    "int16_t": (-(2**15), 2**15 - 1), "uint16_t": (0, 2**16 - 1),
    "int32_t": (-(2**31), 2**31 - 1), "uint32_t": (0, 2**32 - 1),
    "int64_t": (-(2**63), 2**63 - 1), "uint64_t": (0, 2**64 - 1),
}  # fmt: skip


# ------------------------------------------------------------------ random fields
def random_float32(rng: random.Random) -> float:
    """Any finite float32 bit pattern: huge, tiny, denormal, negative zero."""
    while True:
        bits = rng.getrandbits(32)
        if (bits >> 23) & 0xFF != 0xFF:  # exponent all ones: inf or NaN (the evil floats)
            return struct.unpack("<f", struct.pack("<I", bits))[0]


def random_float64(rng: random.Random) -> float:
    while True:
        bits = rng.getrandbits(64)
        if (bits >> 52) & 0x7FF != 0x7FF:
            return struct.unpack("<d", struct.pack("<Q", bits))[0]


def _random_value(ftype: str, rng: random.Random) -> Any:
    if ftype == "float":
        return random_float32(rng)
    if ftype == "double":
        return random_float64(rng)
    lo, hi = _INT_RANGES[ftype]
    return rng.randint(lo, hi)


def random_message(cls: type[mav.MAVLink_message], rng: random.Random) -> mav.MAVLink_message:
    """`cls` with every field random within its wire type (arrays filled, char as bytes)."""
    args = []
    for name, ftype in zip(cls.fieldnames, cls.fieldtypes, strict=True):
        n = cls.array_lengths[cls.ordered_fieldnames.index(name)]
        if ftype == "char":
            args.append(rng.randbytes(max(n, 1)))
        elif n:
            args.append([_random_value(ftype, rng) for _ in range(n)])
        else:
            args.append(_random_value(ftype, rng))
    return cls(*args)


DIALECT = sorted(mav.mavlink_map.values(), key=lambda c: c.id)


# ---------------------------------------------------------------- the good vehicle
@dataclass(frozen=True, slots=True)
class Truth:
    """Where the vehicle is at `t_s`: a 40 m circle at 5 m/s, 25 m above home."""

    north_m: float
    east_m: float
    alt_m: float
    vn_mps: float
    ve_mps: float
    vd_mps: float
    yaw_rad: float
    yaw_rate_rps: float
    roll_rad: float


def truth(t_s: float) -> Truth:
    w = SPEED_MPS / CIRCLE_R_M
    a = w * t_s
    north, east = CIRCLE_R_M * math.sin(a), CIRCLE_E_M + CIRCLE_R_M * math.cos(a)
    vn, ve = SPEED_MPS * math.cos(a), -SPEED_MPS * math.sin(a)
    alt = ALT_M + 1.0 * math.sin(0.3 * t_s)
    vd = -0.3 * math.cos(0.3 * t_s)
    yaw = math.atan2(ve, vn)
    roll = math.atan(SPEED_MPS * -w / 9.81)  # a left turn
    return Truth(north, east, alt, vn, ve, vd, yaw, -w, roll)


def good_telemetry(c: mav.MAVLink, t_s: float) -> list[mav.MAVLink_message]:
    s = truth(t_s)
    boot_ms = int(t_s * 1000) & 0xFFFFFFFF
    lat = HOME_LAT_E7 + round(s.north_m / LATLON_TO_M)
    lon = HOME_LON_E7 + round(s.east_m / (LATLON_TO_M * math.cos(math.radians(HOME_LAT_E7 * 1e-7))))
    hdg_cdeg = round(math.degrees(s.yaw_rad) % 360 * 100) % 36000
    return [
        c.attitude_encode(boot_ms, s.roll_rad, 0.02, s.yaw_rad, 0.0, 0.0, s.yaw_rate_rps),
        c.local_position_ned_encode(boot_ms, s.north_m, s.east_m, -s.alt_m,
                                    s.vn_mps, s.ve_mps, s.vd_mps),
        c.global_position_int_encode(boot_ms, lat, lon, round((400 + s.alt_m) * 1000),
                                     round(s.alt_m * 1000), round(s.vn_mps * 100),
                                     round(s.ve_mps * 100), round(s.vd_mps * 100), hdg_cdeg),
        c.vfr_hud_encode(SPEED_MPS, SPEED_MPS, hdg_cdeg // 100, 45, 400 + s.alt_m, -s.vd_mps),
    ]  # fmt: skip


def good_heartbeat(c: mav.MAVLink) -> mav.MAVLink_message:
    return c.heartbeat_encode(mav.MAV_TYPE_QUADROTOR, mav.MAV_AUTOPILOT_ARDUPILOTMEGA,
                              BASE_MODE, GUIDED, mav.MAV_STATE_ACTIVE)  # fmt: skip


def good_state(c: mav.MAVLink) -> list[mav.MAVLink_message]:
    """Heartbeat (GUIDED, armed) and EXTENDED_SYS_STATE (in air)."""
    return [good_heartbeat(c),
            c.extended_sys_state_encode(0, mav.MAV_LANDED_STATE_IN_AIR)]  # fmt: skip


def good_home(c: mav.MAVLink) -> mav.MAVLink_message:
    return c.home_position_encode(HOME_LAT_E7, HOME_LON_E7, 400_000, 0, 0, 0,
                                  [1, 0, 0, 0], 0, 0, 0)  # fmt: skip


# ------------------------------------------------------------------------ verdicts
def _speed(*v: float) -> float:
    return math.sqrt(sum(x * x for x in v))


def verdict(msg: mav.MAVLink_message, max_range_m: float) -> tuple[str | None, bool]:
    """(verdict, non_finite) for a gated message from the vehicle's system; verdict None:
    near a bound (redraw it). `non_finite`: a NaN or inf in a field the verdict rests on."""
    kind = msg.get_type()
    if kind in READ_FIELDS:
        read = [getattr(msg, f) for f in READ_FIELDS[kind]]
        unread = [getattr(msg, f) for f in msg.fieldnames
                  if f not in READ_FIELDS[kind] and isinstance(getattr(msg, f), float)]
        if not all(math.isfinite(x) for x in read):
            return MUST_REJECT, True
        if kind == "ATTITUDE":
            roll, pitch, yaw, rate = read
            if abs(roll) > 3.3 or abs(pitch) > 1.7 or abs(yaw) > 3.3 or abs(rate) > 1e3:
                return MUST_REJECT, False
            if not (abs(roll) < 3.0 and abs(pitch) < 1.5 and abs(yaw) < 3.0 and abs(rate) < 10):
                return None, False
            sane_unread = all(abs(x) < 10 for x in unread)  # rollspeed, pitchspeed
        else:
            speed = _speed(*read) if kind == "LOCAL_POSITION_NED" else abs(read[0])
            if speed > 1e3:
                return MUST_REJECT, False
            if not speed < 50:
                return None, False
            sane_unread = all(abs(x) < 1e3 for x in unread)
        if sane_unread and kind == "VFR_HUD":
            sane_unread = 0 <= msg.heading < 360 and msg.throttle <= 100
        if not sane_unread:
            nan = not all(math.isfinite(x) for x in unread)
            return MAY_REJECT, nan  # nonsense only where flyer does not read
        return MUST_ACCEPT, False
    if kind == "GLOBAL_POSITION_INT":
        # Flyer checks the altitude; any other order rejects these too (out of reach, or
        # a jump of kilometres from the vehicle's 25 m within a fraction of a second).
        alt_m = msg.relative_alt / 1000.0
        if abs(alt_m) > max_range_m or abs(alt_m - ALT_M) > 2_000:
            return MUST_REJECT, False
        return None, False
    if kind == "HOME_POSITION":
        # invalid latitude/longitude, or home moving kilometres while flying
        moved_m = math.hypot(msg.latitude - HOME_LAT_E7, msg.longitude - HOME_LON_E7) * 0.011
        return (MUST_REJECT if moved_m > 1_000 else None), False
    if kind == "EXTENDED_SYS_STATE":
        if not 0 <= msg.landed_state <= mav.MAV_LANDED_STATE_LANDING:
            return MUST_REJECT, False
        vtol_ok = msg.vtol_state <= mav.MAV_VTOL_STATE_FW
        return (MUST_ACCEPT if vtol_ok else MAY_REJECT), False
    raise ValueError(kind)


# ---------------------------------------------------------------------------- junk
@dataclass(slots=True)
class Junk:
    sysid: int
    compid: int
    msg: mav.MAVLink_message  # fields as flyer will decode them (float32-rounded)
    tag: str  # dialect, evil_float, random_gpi, foreign
    verdict: str | None = None  # for gated messages of system 1
    non_finite: bool = False
    fill_good: tuple[str, ...] = ()  # evil_float: the other fields are the truth at send time


def _roundtrip(msg: mav.MAVLink_message) -> mav.MAVLink_message:
    """The message as decoded on the far side (float32 rounding of random values)."""
    c = mav.MAVLink(None, srcSystem=1, srcComponent=1)
    out = mav.MAVLink(None)
    out.robust_parsing = True
    got = out.parse_buffer(msg.pack(c))
    assert got and len(got) == 1 and got[0].get_type() == msg.get_type(), msg
    return got[0]


def _settled(cls: type[mav.MAVLink_message], rng: random.Random, max_range_m: float) -> Junk:
    """A random `cls` from the vehicle's system; gated ones redrawn off the bounds."""
    while True:
        msg = _roundtrip(random_message(cls, rng))
        if msg.get_type() not in GATED:
            return Junk(1, 1, msg, "dialect")
        v, nf = verdict(msg, max_range_m)
        if v is not None:
            return Junk(1, 1, msg, "dialect", v, nf)


def make_junk(seed: int, *, dialect_rounds: int, evil: int, random_gpi: int, foreign: int,
              max_range_m: float) -> list[Junk]:  # fmt: skip
    """The hostile traffic, shuffled: every dialect message random `dialect_rounds` times
    from the vehicle's own component (plus one round from its other components: a gimbal,
    a camera, a companion), `evil` ATTITUDE / LOCAL_POSITION_NED / VFR_HUD with NaN, +-inf,
    +-1e38, `random_gpi` GLOBAL_POSITION_INT of random 32-bit values, and `foreign`
    random messages from systems 2, 51 (a SiK radio's id) and 255 (a GCS's)."""
    rng = random.Random(seed)
    junk: list[Junk] = []
    for _ in range(dialect_rounds):
        junk += [_settled(cls, rng, max_range_m) for cls in DIALECT]
    for cls in DIALECT:  # system 1's other components: their own sequence numbers
        j = _settled(cls, rng, max_range_m)
        j.compid = rng.choice((mav.MAV_COMP_ID_GIMBAL, mav.MAV_COMP_ID_CAMERA,
                               mav.MAV_COMP_ID_ONBOARD_COMPUTER, 0, 255))  # fmt: skip
        junk.append(j)
    evil_classes = {k: mav.mavlink_map[getattr(mav, f"MAVLINK_MSG_ID_{k}")] for k in READ_FIELDS}
    for _ in range(evil):
        kind = rng.choice(tuple(READ_FIELDS))
        cls = evil_classes[kind]
        floats = [f for f, t in zip(cls.fieldnames, cls.fieldtypes, strict=True) if t == "float"]
        # mostly one evil field that flyer reads; some in a field it ignores; some several
        unread = [f for f in floats if f not in READ_FIELDS[kind]]
        r = rng.random()
        if r < 0.8:
            bad = [rng.choice(READ_FIELDS[kind])]
        elif r < 0.9:
            bad = [rng.choice(unread)]
        else:
            bad = rng.sample(floats, rng.randint(2, len(floats)))
        msg = random_message(cls, rng)  # placeholders: filled with the truth when sent
        for f in floats:
            setattr(msg, f, 0.0)
        for f in bad:
            setattr(msg, f, rng.choice(EVIL_FLOATS))
        v, nf = verdict(msg, max_range_m)
        if v == MUST_ACCEPT:  # evil only outside the read fields
            v = MAY_REJECT
            nf = any(not math.isfinite(getattr(msg, f)) for f in bad)
        junk.append(Junk(1, 1, msg, "evil_float", v, nf,
                         tuple(f for f in floats if f not in bad)))  # fmt: skip
    gpi = mav.MAVLink_global_position_int_message
    for _ in range(random_gpi):
        j = _settled(gpi, rng, max_range_m)
        j.tag = "random_gpi"
        junk.append(j)
    for i in range(foreign):
        sysid = (2, 51, 255)[i % 3]
        cls = rng.choice(DIALECT)
        if sysid == 51 and rng.random() < 0.3:
            cls = mav.MAVLink_radio_status_message  # what a radio sends; the others are junk
        msg = _roundtrip(random_message(cls, rng))
        compid = 68 if sysid == 51 and rng.random() < 0.5 else rng.randint(0, 255)
        junk.append(Junk(sysid, compid, msg, "foreign"))
    rng.shuffle(junk)
    return junk


# ---------------------------------------------------------------------------- peer
def udp_socket_queue(port: int) -> tuple[int, int] | None:
    """(rx_queue bytes, drops) of the UDP socket bound to 127.0.0.1:`port` (Linux)."""
    want = f"0100007F:{port:04X}"
    try:
        with open("/proc/net/udp") as f:
            for line in f:
                parts = line.split()
                if len(parts) > 12 and parts[1] == want:
                    return int(parts[4].split(":")[1], 16), int(parts[12])
    except OSError:
        return None
    return None


@dataclass(slots=True)
class Received:
    t_s: float  # monotonic, at the peer
    phase: str  # behave | junk | after
    msg: mav.MAVLink_message


@dataclass(slots=True)
class PeerStats:
    sent: Counter[str] = field(default_factory=Counter)  # junk by tag
    sent_by_system: Counter[int] = field(default_factory=Counter)
    radio_status_from_51: int = 0
    reasserts: int = 0
    good_sent: int = 0
    vehicle_packets: int = 0  # system 1, component 1: one sequence counter
    max_flyer_queue_bytes: int = 0
    flow_waits: int = 0
    junk_s: float = 0.0  # how long the junk took to send
    good_alt_m: list[float] = field(default_factory=list)


class HostilePeer:
    """System 1 on 127.0.0.1: behaves, then sends `junk` while it keeps behaving."""

    QUEUE_LIMIT_BYTES = 48_000  # flyer's socket holds 212,992 by default: never drop
    PACKETS_PER_DATAGRAM = 8

    def __init__(self, junk: list[Junk]) -> None:
        self.sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        self.sock.setsockopt(socket.SOL_SOCKET, socket.SO_RCVBUF, 1 << 22)
        self.sock.bind(("127.0.0.1", 0))
        self.sock.setblocking(False)
        self.port = self.sock.getsockname()[1]
        self.vehicle = mav.MAVLink(None, srcSystem=1, srcComponent=1)
        self._others: dict[tuple[int, int], mav.MAVLink] = {}
        self.parser = mav.MAVLink(None)
        self.parser.robust_parsing = True
        self.junk = junk
        self.stats = PeerStats()
        self.received: list[Received] = []
        self.flyer_addr: tuple[str, int] | None = None
        self.phase = "behave"
        self.junk_done = threading.Event()
        self._start_junk = threading.Event()
        self._stop = threading.Event()
        self._t0 = time.monotonic()
        self._rng = random.Random(1)
        self.error: BaseException | None = None
        self._thread = threading.Thread(target=self._run, name="hostile-peer", daemon=True)

    # -------------------------------------------------------------- control
    def start(self) -> None:
        self._thread.start()

    def start_junk(self) -> None:
        self._start_junk.set()

    def stop(self) -> None:
        self._stop.set()
        self._thread.join(5)
        self.sock.close()

    def flyer_queue(self) -> tuple[int, int] | None:
        return udp_socket_queue(self.flyer_addr[1]) if self.flyer_addr else None

    def setpoints(self) -> list[Received]:
        return [r for r in self.received if r.msg.get_type() == "SET_POSITION_TARGET_LOCAL_NED"]

    def gimbal(self) -> list[Received]:
        return [r for r in self.received if r.msg.get_type() == "GIMBAL_MANAGER_SET_PITCHYAW"]

    # ------------------------------------------------------------- sending
    def _vehicle_bytes(self, msgs: list[mav.MAVLink_message]) -> bytes:
        out = bytearray()
        for m in msgs:
            out += m.pack(self.vehicle)
            self.vehicle.seq = (self.vehicle.seq + 1) % 256
            self.stats.vehicle_packets += 1
        return bytes(out)

    def _send(self, data: bytes) -> None:
        if self.flyer_addr is not None and data:
            self.sock.sendto(data, self.flyer_addr)

    def _junk_bytes(self, j: Junk, now_s: float) -> bytes:
        msg = j.msg
        if j.fill_good:  # an evil float among the vehicle's true values
            true = good_telemetry(mav.MAVLink(None), now_s - self._t0)
            src = next(m for m in true if m.get_type() == msg.get_type())
            for f in j.fill_good:
                setattr(msg, f, getattr(src, f))
            for f in msg.fieldnames:
                if f not in j.fill_good and not isinstance(getattr(msg, f), float):
                    setattr(msg, f, getattr(src, f))
        self.stats.sent[j.tag] += 1
        self.stats.sent_by_system[j.sysid] += 1
        if j.sysid == 51 and j.compid == 68 and msg.get_type() == "RADIO_STATUS":
            self.stats.radio_status_from_51 += 1  # a SiK radio's own (51, 68): not foreign
        if (j.sysid, j.compid) == (1, 1):
            data = self._vehicle_bytes([msg])
        else:
            codec = self._others.get((j.sysid, j.compid))
            if codec is None:
                codec = self._others[(j.sysid, j.compid)] = mav.MAVLink(
                    None, srcSystem=j.sysid, srcComponent=j.compid)
            codec.seq = self._rng.randrange(256)  # junk's numbering is its own
            data = msg.pack(codec)
        if j.sysid == 1 and msg.get_type() in STATEFUL:
            self.stats.reasserts += 1
            data += self._vehicle_bytes(good_state(self.vehicle))
        return data

    # ----------------------------------------------------------- receiving
    def _on_datagram(self, data: bytes, addr: tuple[str, int]) -> None:
        if self.flyer_addr is None:
            self.flyer_addr = addr
            # home first: flyer takes HOME_POSITION as the fence's centre before arming
            self._send(self._vehicle_bytes([good_home(self.vehicle), *good_state(self.vehicle)]))
        try:
            msgs = self.parser.parse_buffer(data) or []
        except Exception:
            msgs = []
        now_s = time.monotonic()
        for m in msgs:
            kind = m.get_type()
            if kind in ("SET_POSITION_TARGET_LOCAL_NED", "GIMBAL_MANAGER_SET_PITCHYAW"):
                self.received.append(Received(now_s, self.phase, m))
            elif kind == "COMMAND_LONG":
                ack = self.vehicle.command_ack_encode(
                    m.command, mav.MAV_RESULT_ACCEPTED, 0, 0, m.get_srcSystem(),
                    m.get_srcComponent())
                self._send(self._vehicle_bytes([ack]))
            elif kind == "TIMESYNC" and m.tc1 == 0:
                answer = self.vehicle.timesync_encode(time.monotonic_ns(), m.ts1)
                self._send(self._vehicle_bytes([answer]))

    # ----------------------------------------------------------------- loop
    def _run(self) -> None:
        try:
            self._loop()
        except BaseException as exc:
            self.error = exc

    def _loop(self) -> None:
        period_s = 1 / 30
        next_tel = next_state = next_home = time.monotonic()
        i = 0
        junk_t0 = math.nan
        while not self._stop.is_set():
            now = time.monotonic()
            wait = max(0.0, min(next_tel, next_state, next_home) - now)
            if self.phase == "junk" and i < len(self.junk):
                wait = min(wait, 0.004)
            readable, _, _ = select.select([self.sock], [], [], wait)
            if readable:
                while True:
                    try:
                        data, addr = self.sock.recvfrom(65536)
                    except BlockingIOError:
                        break
                    self._on_datagram(data, addr)
            if self.flyer_addr is None:
                continue
            now = time.monotonic()
            if now >= next_tel:
                t = now - self._t0
                self.stats.good_alt_m.append(truth(t).alt_m)
                for m in good_telemetry(self.vehicle, t):  # one datagram each, as ArduPilot
                    self._send(self._vehicle_bytes([m]))
                    self.stats.good_sent += 1
                next_tel += period_s
                if next_tel < now:
                    next_tel = now + period_s
            if now >= next_state:
                self._send(self._vehicle_bytes(good_state(self.vehicle)))
                next_state = max(next_state + 0.1, now)  # EXTENDED_SYS_STATE at 10 Hz
            if now >= next_home:
                self._send(self._vehicle_bytes([good_home(self.vehicle)]))
                next_home = max(next_home + 0.5, now)
            if self.phase == "behave" and self._start_junk.is_set():
                self.phase = "junk"
                junk_t0 = now
            if self.phase != "junk":
                continue
            if i >= len(self.junk):
                self.stats.junk_s = now - junk_t0
                self.phase = "after"
                self.junk_done.set()
                continue
            q = self.flyer_queue()
            if q is not None:
                self.stats.max_flyer_queue_bytes = max(self.stats.max_flyer_queue_bytes, q[0])
                if q[0] > self.QUEUE_LIMIT_BYTES:
                    self.stats.flow_waits += 1
                    continue
            batch = self.junk[i : i + self.PACKETS_PER_DATAGRAM]
            i += len(batch)
            self._send(b"".join(self._junk_bytes(j, now) for j in batch))
