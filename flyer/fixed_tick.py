"""The fixed tick: the bench's baseline of when a step runs (`Daemon.FIXED_TICK`).

Every step at absolute deadlines of `vehicle.rate_hz`, as flyer ran before issue 22:
the tick reads the paddle and head ports and, flying, the vehicle's datagrams itself
(issue 13's fewest wake-ups), so an input waits for the next deadline, half a period on
average. flyer flies on arrival (flyer.daemon, flyer.control.pacer); this stays so that
one bench run measures both (benchmarks.flyer_proc --trigger tick). It is the daemon's
other trigger, so it runs the daemon's own steps (its private methods) and ports.
"""

from __future__ import annotations

import time
from typing import TYPE_CHECKING, Any

from flyer.clock import DeadlineTimer, realtime_scheduled
from flyer.control.tick import Phase
from flyer.devices.serial_device import DevicePort

if TYPE_CHECKING:
    from flyer.daemon import Daemon

STALL_S = 0.25  # a tick this late is a stall: skip ahead instead of catching up
# Phases in which the fixed tick reads the vehicle's datagrams itself (FIXED_TICK, a UDP
# link): flying, where nothing waits on an answer (arming and the takeoff come before).
TICK_READS_LINK = frozenset({Phase.STEER, Phase.CLIMB})
TICK_READS_LINK_MIN_HZ = 20.0


def tick_port(source: Any) -> DevicePort | None:
    """The device port of a source whose samples the tick may read itself, or None (a
    scripted pilot, a UDP head tracker, a joystick sampled on its own clock)."""
    port = getattr(source, "tick_port", None)
    if isinstance(port, DevicePort):
        port.drained_by_owner = True
        return port
    return None


async def fixed_tick(d: Daemon) -> None:
    """The bench's baseline (FIXED_TICK): every step at absolute deadlines of
    `vehicle.rate_hz`; the tick reads the paddle and head ports and, flying, the
    vehicle's datagrams itself, and sends the gimbal's and the platform's after its
    setpoint. An input waits for the next deadline: half a period on average."""
    s = d.session
    assert s is not None
    period_s = 1.0 / d.cfg.vehicle.rate_hz
    one_wake = d.ONE_WAKE_DEADLINE
    if one_wake is None:
        one_wake = realtime_scheduled()
    timer = DeadlineTimer.open() if one_wake else None
    paddle_port, head_port = d._tick_paddle_port, d._tick_head_port
    # Not at a low rate: the socket's buffer (~256 small datagrams on loopback, fewer
    # on a network card) must hold a whole period's telemetry.
    link_ownable = (s.endpoint.can_own_reads
                    and d.cfg.vehicle.rate_hz >= TICK_READS_LINK_MIN_HZ)  # fmt: skip
    deadline = time.monotonic()
    try:
        while True:
            if d._tick_link is not None:  # the vehicle's telemetry since the last tick
                d._tick_link.drain()
            if paddle_port is not None:  # after the link's: the hand's newest, last
                paddle_port.drain()
            now_s = time.monotonic()
            d._step(now_s)
            owned = d._tick_link is not None
            if link_ownable and owned != (d.phase in TICK_READS_LINK):
                # flying: the tick reads the vehicle's datagrams itself; otherwise (the
                # start, the takeoff's commands, the stop) the loop, answers at once
                if d._tick_link is None and s.endpoint.own_reads(True):
                    d._tick_link = s.endpoint
                elif d._tick_link is None:  # no arrival stamps here: the loop reads
                    link_ownable = False
                else:
                    s.endpoint.own_reads(False)
                    d._tick_link = None
            if head_port is not None:
                head_port.drain()
            if d.gimbal_out is not None and d.phase != Phase.WAITING:
                d._aim(now_s)
            d._feedback_step(time.monotonic())
            deadline += period_s
            if deadline - time.monotonic() < -STALL_S:
                # a stall (the machine paused us): re-anchor rather than burst. Anything
                # shorter is caught up, so no tick is lost and the rate does not drift.
                d.tick_overruns += 1
                deadline = time.monotonic() + period_s
            await d._wait_deadline(timer, deadline)
            d.tick_lateness.add(time.monotonic() - deadline)
    finally:
        if timer is not None:
            timer.close()
