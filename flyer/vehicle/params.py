"""The MAVLink parameter protocol, client side (https://mavlink.io/en/services/parameter.html).

PARAM_REQUEST_READ (by name) and PARAM_REQUEST_LIST ask; the vehicle answers each with a
PARAM_VALUE. PARAM_SET is acknowledged by the PARAM_VALUE it sends back: the value it now
holds, which is the one asked for (within float32 rounding) or, for a value it refused,
another one. An unknown name gets no answer at all (ArduPilot's GCS_Param.cpp
handle_param_request_read / handle_param_set look the name up and return when it is not
found), so "unknown" is "no answer after every retry".

Values travel as a float. ArduPilot sends every parameter as MAV_PARAM_TYPE_REAL32 and
casts integers to float (MAV_PROTOCOL_CAPABILITY_PARAM_ENCODE_C_CAST); PX4 packs an integer's
bytes into the float (PARAM_ENCODE_BYTEWISE), so its INT32 value 1 arrives as the float
1.4e-45: decode by param_type. Names are up to 16 characters, NUL-padded, with no NUL when
exactly 16 long.

Nothing here blocks: each request is a coroutine awaiting its own future, resolved by
`on_param_value`, which the vehicle session calls for every PARAM_VALUE it receives.
"""

from __future__ import annotations

import asyncio
import enum
import math
import struct
import time
from collections.abc import Callable
from dataclasses import dataclass

import structlog
from pymavlink.dialects.v20 import ardupilotmega as mav

log = structlog.get_logger("flyer.params")

NAME_MAX = 16  # MAVLink param_id: char[16]
FLOAT32_MAX = 3.4028234663852886e38
MAX_REASK = 200  # indices asked again one by one after a PARAM_REQUEST_LIST
MAX_VALUES = 4096  # names kept (ArduCopter has about 1300, PX4 about 1500): a flood is bounded
# On a lossy link a parameter the vehicle has can lose all its tries and pass for unknown.
# The tries grow with the loss measured on the names that did answer, so that this stays
# below MISS_CHANCE (3 tries at 10 % loss, 25 at a round trip's 75 %), up to MAX_TRIES.
MISS_CHANCE = 1e-3
MAX_TRIES = 30

# struct formats of the integer MAV_PARAM_TYPEs that fit the 4 bytes of a float (bytewise
# encoding); the 64-bit types do not fit in PARAM_VALUE at all.
_INT_FORMATS = {
    mav.MAV_PARAM_TYPE_UINT8: "<B",
    mav.MAV_PARAM_TYPE_INT8: "<b",
    mav.MAV_PARAM_TYPE_UINT16: "<H",
    mav.MAV_PARAM_TYPE_INT16: "<h",
    mav.MAV_PARAM_TYPE_UINT32: "<I",
    mav.MAV_PARAM_TYPE_INT32: "<i",
}


def type_name(param_type: int) -> str:
    """MAV_PARAM_TYPE_INT32 -> 'INT32', from the dialect's own enum."""
    entry = mav.enums["MAV_PARAM_TYPE"].get(param_type)
    return entry.name.removeprefix("MAV_PARAM_TYPE_") if entry is not None else str(param_type)


def check_name(name: str) -> str | None:
    """Why `name` cannot be a parameter name, or None if it can."""
    if not name:
        return "is empty"
    if len(name) > NAME_MAX:
        return f"is {len(name)} characters long (a MAVLink parameter name has at most {NAME_MAX})"
    if not name.isascii() or not name.isprintable() or " " in name:
        return "must be printable ASCII without spaces"
    return None


def encode_name(name: str) -> bytes:
    """The param_id bytes; pymavlink NUL-pads to 16. ValueError for an unusable name."""
    problem = check_name(name)
    if problem is not None:
        raise ValueError(f"parameter name {name!r} {problem}")
    return name.encode("ascii")


def decode_name(raw: str | bytes) -> str:
    """param_id as received: up to the first NUL (none when 16 characters long)."""
    if isinstance(raw, bytes):
        raw = raw.decode("ascii", errors="replace")
    return raw.split("\x00", 1)[0]


def to_float32(value: float) -> float:
    """`value` as the float32 a PARAM_VALUE can carry (overflow: +-inf)."""
    if not math.isfinite(value) or abs(value) > FLOAT32_MAX:
        return value if not math.isfinite(value) else math.copysign(math.inf, value)
    return float(struct.unpack("<f", struct.pack("<f", value))[0])


def decode_value(raw: float, param_type: int, bytewise: bool) -> float:
    """The parameter's value from the float of PARAM_VALUE."""
    fmt = _INT_FORMATS.get(param_type)
    if not bytewise or fmt is None:
        return float(raw)  # REAL32, or an integer cast to float (ArduPilot)
    data = struct.pack("<f", raw)
    return float(struct.unpack(fmt, data[: struct.calcsize(fmt)])[0])


def encode_value(value: float, param_type: int, bytewise: bool) -> float:
    """The float to put in PARAM_SET. ValueError if an integer type cannot hold `value`."""
    fmt = _INT_FORMATS.get(param_type)
    if fmt is None:
        return float(value)
    if value != round(value):
        raise ValueError(f"{value:g} is not an integer ({type_name(param_type)})")
    if not bytewise:
        return float(value)
    try:
        data = struct.pack(fmt, int(value)).ljust(4, b"\x00")
    except struct.error:
        raise ValueError(f"{value:g} does not fit {type_name(param_type)}") from None
    wire = float(struct.unpack("<f", data)[0])
    if struct.pack("<f", wire) != data:
        # a signalling-NaN bit pattern: a Python float (a double) quiets it, so pymavlink
        # cannot carry it (int32 -8388607..-4194305 and 2139095041..2143289343)
        raise ValueError(f"{value:g} cannot travel packed in a float through pymavlink")
    return wire


def same_value(echo: float, wanted: float, param_type: int) -> bool:
    """Whether an echo confirms `wanted`: exact for integers, float32 rounding for REAL32."""
    if param_type in _INT_FORMATS:
        return echo == wanted
    w = to_float32(wanted)
    return math.isclose(echo, w, rel_tol=1e-6, abs_tol=1e-9)


@dataclass(frozen=True, slots=True)
class ParamValue:
    """One PARAM_VALUE, decoded."""

    name: str
    value: float  # decoded by param_type (an integer type's value is a whole float)
    param_type: int  # MAV_PARAM_TYPE_*
    index: int
    count: int
    t_s: float


class SetOutcome(enum.StrEnum):
    OK = "ok"  # echoed with the value asked for
    REFUSED = "refused"  # echoed with another value
    NO_ANSWER = "no answer"  # no echo after every retry: an unknown name, or a lost link
    INVALID = "invalid"  # flyer could not encode it (name, integer range)


@dataclass(frozen=True, slots=True)
class SetResult:
    name: str
    wanted: float
    outcome: SetOutcome
    value: float = math.nan  # what the vehicle holds now (its echo), NaN without one
    tries: int = 0
    detail: str = ""


@dataclass(slots=True)
class ParamCounters:
    values_received: int = 0
    rejected: int = 0  # PARAM_VALUEs that could not be decoded (counted, then dropped)
    requests_sent: int = 0
    sets_sent: int = 0
    retries: int = 0


class ParamClient:
    """Reads and sets one vehicle's parameters; never blocks the caller's loop.

    `send` takes an encoded message (the session's endpoint.send); `on_param_value` must
    see every PARAM_VALUE from the vehicle.
    """

    def __init__(
        self,
        send: Callable[[mav.MAVLink_message], bool],
        target_system: int,
        target_component: int,
        *,
        bytewise: bool = False,
        timeout_s: float = 0.5,  # per try: a SiK radio's round trip is 0.1-0.3 s
        retries: int = 2,
        link_loss: Callable[[], float | None] | None = None,  # the link's loss share, 0..1
    ) -> None:
        self._send = send
        self.target_system = target_system
        self.target_component = target_component
        self.bytewise = bytewise
        self.timeout_s = timeout_s
        self.retries = retries
        self._link_loss = link_loss
        self.values: dict[str, ParamValue] = {}  # the newest of each name seen
        self.count = -1  # the vehicle's parameter count, once a PARAM_VALUE said it
        self.counters = ParamCounters()
        self._waiters: dict[str, list[asyncio.Future[ParamValue]]] = {}
        self._listing: asyncio.Event | None = None
        self._exchanges: dict[str, list[int]] = {}  # name -> [tries sent, tries answered]

    def tries_for(self, retries: int | None = None) -> int:
        """How many tries a request gets: the caller's, else 1 + retries, more on a link
        that loses answers (measured over the names that answered at least once)."""
        base = 1 + (self.retries if retries is None else retries)
        if retries is not None:
            return base
        sent = answered = 0
        for s, a in self._exchanges.values():
            if a > 0:
                sent, answered = sent + s, answered + a
        lost = 1.0 - answered / sent if sent >= 5 else 0.0
        # the link's own loss (the vehicle's sequence gaps), taken both ways
        share = self._link_loss() if self._link_loss is not None else None
        if share is not None and math.isfinite(share):
            lost = max(lost, 1.0 - (1.0 - min(max(share, 0.0), 0.99)) ** 2)
        if lost <= 0.1:
            return base
        lost = min(lost, 0.99)
        return min(MAX_TRIES, max(base, math.ceil(math.log(MISS_CHANCE) / math.log(lost))))

    def tries_sent(self, name: str) -> int:
        """Requests (reads and sets) sent for `name` so far."""
        return self._exchanges.get(name, [0, 0])[0]

    def _count(self, name: str, answered: bool) -> None:
        ex = self._exchanges.setdefault(name, [0, 0])
        ex[0] += 1
        ex[1] += answered

    # ---------------------------------------------------------------- receive
    def on_param_value(self, msg: mav.MAVLink_message, t_rx_s: float) -> None:
        """A PARAM_VALUE from the vehicle: decode, keep, wake whoever waits for it."""
        if self.target_component and msg.get_srcComponent() != self.target_component:
            return  # a gimbal's or camera's own parameters, not the autopilot's
        try:
            name = decode_name(msg.param_id)
            param_type = int(msg.param_type)
            value = decode_value(float(msg.param_value), param_type, self.bytewise)
            index, count = int(msg.param_index), int(msg.param_count)
        except (struct.error, ValueError, TypeError, AttributeError, OverflowError):
            self.counters.rejected += 1
            return
        if not name or check_name(name) is not None:
            self.counters.rejected += 1
            return
        pv = ParamValue(name, value, param_type, index, count, t_rx_s)
        self.counters.values_received += 1
        if name in self.values or len(self.values) < MAX_VALUES:
            self.values[name] = pv
        else:
            self.counters.rejected += 1  # kept no more; whoever waits for it still hears it
        self.count = count
        for fut in self._waiters.pop(name, ()):
            if not fut.done():
                fut.set_result(pv)
        if self._listing is not None and len(self.values) >= count:
            self._listing.set()

    # ------------------------------------------------------------------ ask
    def _wait_for(self, name: str) -> asyncio.Future[ParamValue]:
        fut: asyncio.Future[ParamValue] = asyncio.get_running_loop().create_future()
        self._waiters.setdefault(name, []).append(fut)
        return fut

    def _forget(self, name: str, fut: asyncio.Future[ParamValue]) -> None:
        waiters = self._waiters.get(name)
        if waiters is not None and fut in waiters:
            waiters.remove(fut)
            if not waiters:
                del self._waiters[name]

    async def read(
        self, name: str, *, timeout_s: float | None = None, retries: int | None = None
    ) -> ParamValue | None:
        """PARAM_REQUEST_READ by name; the PARAM_VALUE, or None after every retry."""
        raw = encode_name(name)
        timeout_s = self.timeout_s if timeout_s is None else timeout_s
        attempt = 0
        while attempt < self.tries_for(retries):
            fut = self._wait_for(name)
            self.counters.requests_sent += 1
            self.counters.retries += attempt > 0
            attempt += 1
            self._send(mav.MAVLink_param_request_read_message(
                self.target_system, self.target_component, raw, -1))  # fmt: skip
            try:
                async with asyncio.timeout(timeout_s):  # not wait_for: CPython gh-86296
                    pv = await fut
                self._count(name, True)
                return pv
            except TimeoutError:
                self._count(name, False)
                continue
            finally:
                self._forget(name, fut)
        return None

    async def read_all(
        self, quiet_s: float = 1.0, timeout_s: float = 30.0
    ) -> dict[str, ParamValue]:
        """PARAM_REQUEST_LIST: every parameter, until all `count` are in or none came for
        `quiet_s`; then the missing indices are asked once each by index."""
        self._listing = asyncio.Event()
        end_s = time.monotonic() + timeout_s
        try:
            self.counters.requests_sent += 1
            self._send(mav.MAVLink_param_request_list_message(
                self.target_system, self.target_component))  # fmt: skip
            received = -1
            while time.monotonic() < end_s and self.counters.values_received != received:
                if 0 <= self.count <= len(self.values):
                    break
                received = self.counters.values_received  # quiet for quiet_s: done
                try:
                    async with asyncio.timeout(quiet_s):
                        await self._listing.wait()
                except TimeoutError:
                    pass
            if 0 <= len(self.values) < self.count:
                have = {pv.index for pv in self.values.values()}
                missing = [i for i in range(self.count) if i not in have]
                for index in missing[:MAX_REASK]:  # the count is the wire's: bounded
                    self.counters.requests_sent += 1
                    self._send(mav.MAVLink_param_request_read_message(
                        self.target_system, self.target_component, b"", index))  # fmt: skip
                await asyncio.sleep(min(quiet_s, max(0.0, end_s - time.monotonic())))
        finally:
            self._listing = None
        return dict(self.values)

    async def set(
        self,
        name: str,
        value: float,
        *,
        param_type: int | None = None,
        timeout_s: float | None = None,
        retries: int | None = None,
    ) -> SetResult:
        """PARAM_SET, verified by its PARAM_VALUE echo.

        `param_type` defaults to the type last seen for `name` (PX4 needs the right one:
        its integers are packed by bytes), else REAL32. An echo with another value ends
        that try early; after the last try it is a refusal.
        """
        if param_type is None:
            seen = self.values.get(name)
            param_type = seen.param_type if seen is not None else mav.MAV_PARAM_TYPE_REAL32
        try:
            raw = encode_name(name)
            wire = encode_value(value, param_type, self.bytewise)
        except ValueError as exc:
            return SetResult(name, value, SetOutcome.INVALID, detail=str(exc))
        timeout_s = self.timeout_s if timeout_s is None else timeout_s
        echo: ParamValue | None = None
        attempt = 0
        while attempt < self.tries_for(retries):
            self.counters.sets_sent += 1
            self.counters.retries += attempt > 0
            attempt += 1
            self._send(mav.MAVLink_param_set_message(
                self.target_system, self.target_component, raw, wire, param_type))  # fmt: skip
            fut = self._wait_for(name)
            try:
                async with asyncio.timeout(timeout_s):
                    echo = await fut
            except TimeoutError:
                self._count(name, False)
                continue
            finally:
                self._forget(name, fut)
            self._count(name, True)
            if same_value(echo.value, value, echo.param_type):
                return SetResult(name, value, SetOutcome.OK, echo.value, attempt)
            # another value: try again (it may have been an older message in flight)
        if echo is not None:
            return SetResult(name, value, SetOutcome.REFUSED, echo.value, attempt)
        return SetResult(name, value, SetOutcome.NO_ANSWER, tries=attempt)
