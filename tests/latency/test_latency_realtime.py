"""The emulated radio keeps real time when the event loop is starved.

A task blocks the loop for 50 ms at a time, half of the time, while commands cross the
relay (stock SiK, a loopback plug at the far radio), sent at 20 Hz from a thread, as
another process (a vehicle, a flyer on another core) would send them, whatever this
loop does. The verdict compares the radio's own figures, on its own clock, with those
of an idle copy of the same radio fed the same commands at their send times, with no
event loop at all: a relay that took the frames in when the loop got round to them
(late by up to 50 ms, and in a TDM radio a few ms late can cost a whole 235 ms round)
would be slower than its idle copy; this one, fed the kernel's arrival stamps, is not.
Nothing here depends on how loaded the machine is: the later the loop, the more the
test starves it, and the stamps still hold.
"""

import asyncio
import socket
import statistics
import threading
import time

from flyer.latency.pair import GROUND
from flyer.latency.probe import ProbeDecoder, encode_probe
from flyer.latency.radio import RadioParams, RadioRelay, SikRadioPair

RATE_HZ = 20.0
COMMANDS = 200  # 10 s
STARVE_S = 0.05


def _send_commands(port: int, sent_ns: dict[int, int]) -> None:
    """Commands on absolute deadlines, from outside the event loop."""
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as sock:
        sock.connect(("127.0.0.1", port))
        t0_s = time.monotonic()
        for seq in range(COMMANDS):
            time.sleep(max(0.0, t0_s + seq / RATE_HZ - time.monotonic()))
            t_ns = time.monotonic_ns()
            sock.send(encode_probe(1, seq, t_ns, 21))
            sent_ns[seq] = t_ns


def _round_trips(deliveries, sent_ns: dict[int, int]) -> dict[int, float]:
    """Each command's emission to its echo out of the ground radio, on the model's clock."""
    decoder, out = ProbeDecoder(), {}
    for d in deliveries:
        if d.end != GROUND:
            continue
        decoder.reset()
        for p in decoder.feed(d.data):
            if p.seq not in out and sent_ns.get(p.seq) == p.sent_ns:
                out[p.seq] = d.t_s - p.sent_ns / 1e9
    return out


async def test_round_trip_with_the_loop_starved_50_ms_at_a_time_is_the_idle_radios():
    params = RadioParams(seed=3)
    deliveries = []
    relay = RadioRelay(params, air_peer=None, radio_status_s=None,
                       on_delivery=deliveries.append)  # fmt: skip
    task = asyncio.create_task(relay.run())
    await asyncio.wait_for(relay.ready.wait(), 5)
    starved = [0]
    running = True

    async def starve() -> None:
        while running:
            time.sleep(STARVE_S)  # the whole loop stops: no reads, no timers
            starved[0] += 1
            await asyncio.sleep(STARVE_S)

    starver = asyncio.create_task(starve())
    sent_ns: dict[int, int] = {}
    sender = threading.Thread(target=_send_commands, args=(relay.ground_port, sent_ns))
    try:
        sender.start()
        while sender.is_alive():
            await asyncio.sleep(0.1)
        await asyncio.sleep(1.5)  # the last feedback
    finally:
        running = False
        await starver
        sender.join()
        origin_s = relay.pair._origin_s
        task.cancel()
        await asyncio.gather(task, return_exceptions=True)

    starved_rtt = _round_trips(deliveries, sent_ns)
    # the idle copy: same radio, same seed, same TDM phase, fed at the send times
    idle = SikRadioPair(params, 0.0, loopback_air=True)
    idle._origin_s = origin_s
    idle_out = []
    for seq, t_ns in sorted(sent_ns.items()):
        idle_out += idle.advance(t_ns / 1e9)
        idle.offer(GROUND, encode_probe(1, seq, t_ns, 21), t_ns / 1e9)
    idle_out += idle.advance(max(sent_ns.values()) / 1e9 + 5)
    idle_rtt = _round_trips(idle_out, sent_ns)

    starved_ms = [v * 1e3 for v in starved_rtt.values()]
    idle_ms = [v * 1e3 for v in idle_rtt.values()]
    figures = (f"starved {starved[0]} x {STARVE_S * 1e3:.0f} ms: round trip median "
               f"{statistics.median(starved_ms):.1f} / mean {statistics.fmean(starved_ms):.1f} ms,"
               f" idle radio {statistics.median(idle_ms):.1f} / {statistics.fmean(idle_ms):.1f} ms"
               f"; {len(starved_ms)} and {len(idle_ms)} of {COMMANDS} back")
    print(figures)
    assert starved[0] >= 0.3 * COMMANDS / RATE_HZ / (2 * STARVE_S), figures  # it did starve
    assert len(starved_ms) == len(idle_ms) == COMMANDS, figures
    for stat in (statistics.median, statistics.fmean):
        assert abs(stat(starved_ms) - stat(idle_ms)) <= 0.10 * stat(idle_ms), figures
