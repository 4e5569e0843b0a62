"""The measuring engine of `flyer latency-test`: a link that probes go over (ProbeLink:
the emulated radios, UDP to `flyer echo`, or a serial radio with a loopback plug) and
the sweep of emission frequencies on it (run_sweep), each frequency a warm-up then a
steady state whose round trips and losses flyer.latency.sweep counts.

It stays under flyer/commands/: parse_link reads udp:HOST:PORT with `flyer echo`'s own
reader (flyer.commands.echo), which flyer/latency/, a lower layer, may not import
(import-linter's layers in pyproject.toml).
"""

from __future__ import annotations

import asyncio
import contextlib
import math
import time
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

from flyer.latency.devices import label as device_label
from flyer.latency.probe import ProbeDecoder, encode_probe
from flyer.latency.stats import RollingStats
from flyer.latency.sweep import SweepStep

DEFAULT_SECONDS = 10.0  # steady state a rate: the feedback phase sweeps once (farend.py)
DEFAULT_WARMUP_S = 5.0  # a stock SiK's 1850-byte buffer fills in 3.7 s at 60 Hz
DEFAULT_REPLY_SIZE = 56  # the paper's feedback
DRAIN_MIN_S, DRAIN_MAX_S = 0.5, 3.0  # wait for the last replies: 3 x the worst round trip


@dataclass(frozen=True, slots=True)
class LinkSpec:
    kind: str  # "loopback-radio" | "udp" | "serial"
    host: str = ""
    port: int = 0
    device: str = ""
    baud: int = 0

    def __str__(self) -> str:
        if self.kind == "udp":
            return f"udp:{self.host}:{self.port}"
        if self.kind == "serial":
            return f"serial:{self.device}:{self.baud}"
        return self.kind


def parse_link(text: str) -> LinkSpec:
    text = text.strip()
    if text == "loopback-radio":
        return LinkSpec("loopback-radio")
    from flyer.commands.echo import parse_host_port
    from flyer.link.url import parse_link_url

    if text.startswith("udp:"):
        host, port = parse_host_port(text[4:])
        if port == 0:
            raise ValueError(f"udp needs the echo's port, got {text!r}")
        return LinkSpec("udp", host=host, port=port)
    if text.startswith("serial:"):
        url = parse_link_url(text)
        return LinkSpec("serial", device=url.device, baud=url.baud)
    raise ValueError(
        f"must be loopback-radio, serial:DEVICE:BAUD or udp:HOST:PORT, got {text!r}"
    )


def parse_rates(text: str) -> list[float]:
    rates: list[float] = []
    for part in text.split(","):
        part = part.strip()
        try:
            rate = float(part)
        except ValueError:
            raise ValueError(f"{part!r} is not a number (e.g. --rates 5,10,30)") from None
        if not (math.isfinite(rate) and 0 < rate <= 1000):
            raise ValueError(f"each rate must be in (0, 1000] Hz, got {part}")
        rates.append(rate)
    if not rates:
        raise ValueError("give at least one rate")
    return rates


# -------------------------------------------------------------------- links
class _Stream(asyncio.Protocol):
    def __init__(self, on_bytes: Callable[[bytes, int, bool], None]) -> None:
        self.on_bytes = on_bytes
        self.lost = asyncio.Event()

    def data_received(self, data: bytes) -> None:
        self.on_bytes(data, time.monotonic_ns(), False)

    def connection_lost(self, exc: Exception | None) -> None:
        self.lost.set()


class ProbeLink:
    """Opens the link, sends frames, hands the bytes that come back to `on_bytes`.

    Over UDP the receive time of a datagram is the kernel's (flyer.latency.stamped): a
    busy event loop reads late, the round trip stays true. Over the emulated radio it is
    the model's own: when the ground radio's serial port put the reply's last byte out
    (the relay's `on_delivery`), so the figures are the radio's whatever the load; how
    late the loop then really delivered it is measured apart (`delivery_late_ms`).
    """

    def __init__(
        self, spec: LinkSpec, radio: Any, on_bytes: Callable[[bytes, int, bool], None],
        reply_size: int = 0,
    ) -> None:  # fmt: skip
        self.spec = spec
        self.radio_params = radio
        self.on_bytes = on_bytes
        self.reply_size = reply_size
        self.relay: Any = None
        self._transport: Any = None
        self._sock: Any = None
        self._relay_task: asyncio.Task[None] | None = None
        self._stream: _Stream | None = None
        self._due: dict[bytes, float] = {}  # reply -> when the model delivered it
        self.lateness = RollingStats(100_000)  # s: the loop's delivery after the model's

    def _model_delivery(self, d: Any) -> None:
        if d.end != 0:  # only what comes out at the ground end (the laptop's)
            return
        if len(self._due) > 10_000:
            self._due.clear()  # replies the socket never returned: forget them
        self._due[d.data] = d.t_s
        self.on_bytes(d.data, round(d.t_s * 1e9), True)

    async def open(self) -> None:
        from flyer.latency.stamped import StampedSocket
        from flyer.link.mavlink import LinkError

        loop = asyncio.get_running_loop()
        spec = self.spec
        try:
            if spec.kind == "loopback-radio":
                from flyer.latency.farend import FeedbackFarEnd
                from flyer.latency.radio import RadioRelay

                far_end = FeedbackFarEnd() if self.reply_size else None  # else: a plug
                self.relay = RadioRelay(self.radio_params, air_peer=None, radio_status_s=None,
                                        far_end=far_end, on_delivery=self._model_delivery,
                                        coalesce=False)  # fmt: skip
                self._relay_task = asyncio.create_task(self.relay.run(), name="radio")
                waiter = asyncio.ensure_future(self.relay.ready.wait())
                await asyncio.wait({waiter, self._relay_task},
                                   return_when=asyncio.FIRST_COMPLETED)
                if self._relay_task.done():
                    waiter.cancel()
                    self._relay_task.result()
                target = ("127.0.0.1", self.relay.ground_port)
                self._sock = StampedSocket(loop, remote=target, on_readable=self._readable)
            elif spec.kind == "udp":
                local = ("127.0.0.1", 0) if spec.host.startswith("127.") else ("0.0.0.0", 0)
                if ":" in spec.host:
                    raise LinkError(f"{spec}: IPv6 is not supported here; give an IPv4 address")
                self._sock = StampedSocket(loop, local=local, remote=(spec.host, spec.port),
                                           on_readable=self._readable)  # fmt: skip
            else:
                import serial_asyncio

                self._stream = _Stream(self.on_bytes)
                stream = self._stream
                self._transport, _ = await serial_asyncio.create_serial_connection(
                    loop, lambda: stream, spec.device, baudrate=spec.baud
                )
        except OSError as exc:
            raise LinkError(f"{spec}: {exc.strerror or exc}") from None
        except Exception as exc:  # pyserial raises SerialException, not OSError
            if type(exc).__name__ == "SerialException" or isinstance(exc, ValueError):
                raise LinkError(f"{spec}: {exc}") from None
            raise

    def _readable(self) -> None:
        sock = self._sock
        if sock is None:
            return
        for t_s, data, _addr in sock.drain():
            if self.relay is None:
                self.on_bytes(data, round(t_s * 1e9), True)
                continue
            due_s = self._due.pop(data, None)  # already counted at the model's time
            if due_s is not None:
                self.lateness.add(max(0.0, t_s - due_s))

    def send(self, data: bytes) -> bool:
        if self._sock is not None:
            return bool(self._sock.sendto(data))
        transport = self._transport
        if transport is None or transport.is_closing():
            return False
        try:
            transport.write(data)
        except OSError:
            return False
        return True

    @property
    def errors(self) -> int:
        return self._sock.errors if self._sock is not None else 0

    async def close(self) -> None:
        if self._sock is not None:
            self._sock.close()
            self._sock = None
        if self._transport is not None:
            self._transport.close()
        if self._relay_task is not None:
            self._relay_task.cancel()
            with contextlib.suppress(asyncio.CancelledError):
                await self._relay_task
        await asyncio.sleep(0)


# -------------------------------------------------------------------- the sweep
@dataclass(frozen=True, slots=True)
class SweepPlan:
    rates: list[float]
    size: int = 21
    reply_size: int = DEFAULT_REPLY_SIZE
    seconds: float = DEFAULT_SECONDS
    warmup_s: float = DEFAULT_WARMUP_S
    count: int | None = None  # steady commands per rate (instead of `seconds`)

    def steady_count(self, rate: float) -> int:
        return self.count if self.count is not None else max(1, round(self.seconds * rate))

    def warmup_count(self, rate: float) -> int:
        return math.ceil(self.warmup_s * rate)

    def expected_s(self) -> float:
        return sum((self.warmup_count(r) + self.steady_count(r)) / r + DRAIN_MIN_S
                   for r in self.rates)  # fmt: skip


async def run_sweep(
    spec: LinkSpec,
    plan: SweepPlan,
    radio: Any = None,
    *,
    name: str = "",
    label: str | None = None,
    progress: Callable[[str], None] | None = None,
    stop: asyncio.Event | None = None,
) -> dict[str, Any]:
    """Run every frequency in turn on one link (one device); the JSON-ready result."""
    say = progress or (lambda _line: None)
    who = f"[{name}] " if name else ""
    decoder = ProbeDecoder()
    current: dict[str, Any] = {"tag": -1, "step": None}
    stale = [0]

    def on_bytes(data: bytes, t_rx_ns: int, datagram: bool) -> None:
        if datagram:
            decoder.reset()  # one datagram holds whole frames
        for probe in decoder.feed(data):
            step = current["step"]
            if step is None or probe.step_tag != current["tag"]:
                stale[0] += 1  # a late reply of an earlier frequency
                continue
            if probe.feedback:
                step.on_feedback(probe.fb_seq, probe.seq, probe.sent_ns, probe.commands_seen,
                                 t_rx_ns, probe.hold_us)  # fmt: skip
            else:
                step.on_echo(probe.seq, probe.sent_ns, t_rx_ns)

    link = ProbeLink(spec, radio, on_bytes, plan.reply_size)
    await link.open()
    rows: list[dict[str, Any]] = []
    started_s = time.monotonic()
    base_tag = time.monotonic_ns() & 0x7F  # another run's replies carry other tags
    n = len(plan.rates)
    try:
        for i, rate in enumerate(plan.rates):
            if stop is not None and stop.is_set():
                break
            warm, steady = plan.warmup_count(rate), plan.steady_count(rate)
            step = SweepStep(rate, steady, plan.size, plan.reply_size, steady_from_seq=warm)
            tag = (base_tag + i) & 0x7F
            current["tag"], current["step"] = tag, step
            say(f"{who}[{i + 1}/{n}] {rate:g} Hz: {warm} + {steady} commands of {plan.size} "
                f"bytes (warm-up {warm / rate:.1f} s, steady {steady / rate:.1f} s)")
            before: dict[str, int] | None = None
            link.lateness = RollingStats(100_000)
            for seq in range(warm + steady):
                if seq == warm:
                    before = _radio_snapshot(link)  # the steady state's own figures
                if not await _send_one(link, step, tag, rate, seq, plan, stop):
                    break
                if seq % max(1, round(5 * rate)) == 0 and seq:
                    say(f"{who}    {seq}/{warm + steady} sent, {step.answered} back")
            if before is None:
                before = _radio_snapshot(link)
            await _drain(step, stop)
            row = step.result()
            radio_row = _radio_delta(link, before)
            if radio_row is not None:
                row["radio"] = radio_row
                row["delivery_late_ms"] = link.lateness.summary(1e3, 2)
            rows.append(row)
            say(f"{who}[{i + 1}/{n}] {rate:g} Hz: " + _one_line(row, nothing_back_hint(spec)))
            current["step"] = None
    finally:
        await link.close()
    out: dict[str, Any] = {
        "name": name or str(spec),
        "label": label or (device_label(name) if name else str(spec)),
        "link": str(spec),
        "protocol": "feedback" if plan.reply_size else "echo",
        "size_bytes": plan.size,
        "reply_size_bytes": plan.reply_size,
        "seconds": plan.seconds if plan.count is None else None,
        "count": plan.count,
        "warmup_s": plan.warmup_s,
        "rates_hz": plan.rates,
        "duration_s": round(time.monotonic() - started_s, 2),
        "stale_replies": stale[0],
        "junk_bytes": decoder.junk_bytes,
        "bad_frames": decoder.bad_frames,
        "socket_errors": link.errors,
        "radio": None,
        "rows": rows,
    }
    if radio is not None and spec.kind == "loopback-radio":
        desc = radio.describe()
        down = plan.reply_size or plan.size
        capacity = radio.capacity_bytes_per_s(down)
        desc["capacity_bytes_per_s"] = round(capacity, 1)
        desc["buffer_drain_ms"] = round(1e3 * radio.buffer_bytes / capacity, 1)
        out["radio"] = desc
        out["queue_check"] = _queue_check(rows, desc["buffer_drain_ms"])
    return out


async def _send_one(
    link: ProbeLink, step: SweepStep, tag: int, rate: float, seq: int, plan: SweepPlan,
    stop: asyncio.Event | None,
) -> bool:  # fmt: skip
    """Send command `seq` at its absolute deadline from the step's first; False: stop."""
    if stop is not None and stop.is_set():
        return False
    if step.first_sent_ns is not None:
        deadline_s = step.first_sent_ns / 1e9 + seq / rate
        await asyncio.sleep(max(0.0, deadline_s - time.monotonic()))
    t_ns = time.monotonic_ns()
    if link.send(encode_probe(tag, seq, t_ns, plan.size, rate, plan.reply_size)):
        step.on_sent(seq, t_ns)
    return True


async def _drain(step: SweepStep, stop: asyncio.Event | None) -> None:
    """Wait for the last replies: until the last command is back, or 3 x the worst round trip."""
    start_s = time.monotonic()
    while not step.complete:
        worst_s = step.rtt.max if len(step.rtt) else 1.0
        wait_s = min(DRAIN_MAX_S, max(DRAIN_MIN_S, 3 * worst_s))
        if time.monotonic() - start_s >= wait_s or (stop is not None and stop.is_set()):
            return
        await asyncio.sleep(0.01)


def _queue_check(rows: list[dict[str, Any]], drain_ms: float) -> dict[str, Any]:
    """Bounded queues: no round trip above the idle one plus the buffer's drain time."""
    maxes = [r["rtt_ms"]["max"] for r in rows if r["rtt_ms"]]
    growth = [r["rtt_trend"]["growth_ms"] for r in rows if r.get("rtt_trend")]
    if not maxes:
        return {}
    idle = maxes[0]  # the lowest rate: nothing queues
    return {"idle_max_ms": idle, "drain_ms": drain_ms, "bound_ms": round(idle + drain_ms, 1),
            "worst_max_ms": max(maxes), "within": max(maxes) <= idle + drain_ms,
            "largest_growth_ms": max(growth, default=None)}  # fmt: skip


def _radio_snapshot(link: ProbeLink) -> dict[str, int] | None:
    pair = link.relay.pair if link.relay is not None else None
    if pair is None:
        return None
    totals: dict[str, int] = {}
    for st in pair.stats:
        st.max_queue_bytes = st.queue_bytes  # the steady state's own peak from here
        for k, v in st.as_dict().items():
            totals[k] = totals.get(k, 0) + v
    return totals


def _radio_delta(link: ProbeLink, before: dict[str, int] | None) -> dict[str, int] | None:
    pair = link.relay.pair if link.relay is not None else None
    if pair is None or before is None:
        return None

    def delta(name: str) -> int:
        return sum(getattr(st, name) for st in pair.stats) - before[name]

    drops = {name: delta(name) for name in ("host_dropped", "buffer_dropped", "out_dropped")}
    return {
        "max_queue_bytes": max(st.max_queue_bytes for st in pair.stats),
        "max_queue_up_bytes": pair.stats[0].max_queue_bytes,
        "max_queue_down_bytes": pair.stats[1].max_queue_bytes,
        # over capacity: the serial line (host_dropped), the air (buffer_dropped) or the
        # far serial port (out_dropped) could not keep up
        "dropped": sum(drops.values()),
        **drops,
        "air_lost": delta("air_lost"),
        "air_packets": delta("air_packets"),
        "retries": delta("retries"),
    }


# -------------------------------------------------------------------- a row as text
def ms_text(row: dict[str, Any], key: str) -> str:
    rtt = row.get("rtt_ms")
    return f"{rtt[key]:.1f}" if rtt else "-"


def pct_text(value: float | None) -> str:
    return "-" if value is None else f"{value:.1f}"


def nothing_back_hint(spec: LinkSpec) -> str:
    """What to check when nothing at all came back over `spec`."""
    if spec.kind == "udp":
        return "is `flyer echo` running at the far end?"
    if spec.kind == "serial":
        return "is the loopback plug on the far radio, and the radio powered?"
    return "the emulated radio lost or dropped every frame"


def _one_line(row: dict[str, Any], hint: str = "") -> str:
    if row.get("nothing_back") and row["sent"]:  # which way it failed cannot be told
        return f"{row['sent']} sent, nothing came back" + (f" ({hint})" if hint else "")
    text = (f"{row['sent']} sent, {row['received']} back, loss {pct_text(row['loss_pct'])} %")
    if "uplink" in row:  # feedback frames come on the far end's own clock, not one a command
        text = (f"{row['sent']} sent, {row['received']} feedback frames back (the far end's "
                f"own clock, not echoes), loss {pct_text(row['loss_pct'])} %")
        text += (f" (up {pct_text(row['uplink']['loss_pct'])}, "
                 f"down {pct_text(row['downlink']['loss_pct'])})")
        if not row["received"]:
            text += " (no feedback in the steady state: which way was lost is unknown)"
    text += (f", rtt median {ms_text(row, 'median')} ms, p95 {ms_text(row, 'p95')} ms, "
             f"max {ms_text(row, 'max')} ms")  # fmt: skip
    radio = row.get("radio")
    if radio and (radio["dropped"] or radio["max_queue_bytes"] > 500):
        text += (f"; radio queue up to {radio['max_queue_bytes']} B, "
                 f"{radio['dropped']} dropped (over capacity)")
    return text + _unreported_text(row)


def _unreported_text(row: dict[str, Any]) -> str:
    """The steady commands after the newest the far end reported: why they count as lost."""
    tail = (row.get("uplink") or {}).get("unreported")
    if not tail:
        return ""
    what = "command was" if tail == 1 else f"{tail} commands were"
    return (f"; the last {what} never reported back, counted lost (lost on the way up, "
            "still queued, or reported by feedback lost after the newest that came, which "
            "the down figure cannot count)")
