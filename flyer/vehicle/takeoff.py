"""The simulation's own takeoff (`vehicle.auto_takeoff.enabled`): GUIDED, arm, take off.

Field configs never use it: there the safety pilot takes off and selects GUIDED. Each
refusal is retried and its reason logged once; an accepted command is watched until the
vehicle leaves the ground (the daemon's steps climb out, `TakeoffState.done`).
"""

from __future__ import annotations

import asyncio
import math
import time
from collections.abc import Callable
from dataclasses import dataclass, field

import structlog
from pymavlink.dialects.v20 import ardupilotmega as mav

from flyer.config import AutoTakeoff
from flyer.vehicle.session import RESULT_NAMES, VehicleSession

log = structlog.get_logger("flyer")

HEARTBEAT_WAIT_S = 2.5  # an accepted mode change or arming shows within a heartbeat or two


@dataclass(slots=True)
class TakeoffState:
    sent: bool = False  # a takeoff command is in flight or accepted
    accepted_t_s: float = math.nan
    done: bool = False
    refusals: dict[str, int] = field(default_factory=dict)


async def _until(condition: Callable[[], bool], timeout_s: float, poll_s: float = 0.05) -> bool:
    """Poll `condition` until true or `timeout_s` passes."""
    end_s = time.monotonic() + timeout_s
    while not condition():
        if time.monotonic() >= end_s:
            return False
        await asyncio.sleep(poll_s)
    return True


async def auto_takeoff(
    s: VehicleSession, at: AutoTakeoff, params_ready: asyncio.Event, state: TakeoffState,
    on_sending: Callable[[], None],
) -> None:
    """Simulation only: GUIDED, arm, take off; retry each refusal, log each reason once.
    `on_sending()` just before the takeoff command: the steps pause their setpoints."""
    await s.first_heartbeat.wait()
    await params_ready.wait()  # never arm before the parameter profile holds
    waited_s = time.monotonic()
    said_waiting = False

    def refused(what: str, result: int | None) -> None:
        reason = "no answer" if result is None else RESULT_NAMES.get(result, str(result))
        key = f"{what}: {reason}"
        n = state.refusals.get(key, 0)
        state.refusals[key] = n + 1
        if n == 0:
            log.info("vehicle refused", command=what, result=reason)

    while not state.done:
        if state.sent:
            # Accepted: the tick climbs out. If the vehicle never leaves the ground
            # or disarms, start again.
            await asyncio.sleep(0.2)
            stuck = s.landed and time.monotonic() - state.accepted_t_s > 8.0
            if not s.armed or stuck:
                log.warning("takeoff did not happen, retrying", armed=s.armed)
                state.sent = False
            continue
        if not s.in_guided:
            result = await s.set_guided()
            if result != mav.MAV_RESULT_ACCEPTED:
                refused("GUIDED", result)
                await asyncio.sleep(at.retry_interval_s)
            else:  # the mode shows in the next heartbeat (1 Hz): wait, don't resend
                await _until(lambda: s.in_guided, HEARTBEAT_WAIT_S)
            continue
        if not s.armed:
            waited = time.monotonic() - waited_s > at.ready_timeout_s
            ready = s.ekf_ready or s.prearm_ok or waited
            if not ready:
                if not said_waiting:
                    log.info("waiting for the vehicle's estimator")
                    said_waiting = True
                await asyncio.sleep(0.2)
                continue
            result = await s.arm()
            if result != mav.MAV_RESULT_ACCEPTED:
                refused("arm", result)
                await asyncio.sleep(at.retry_interval_s)
            else:
                await _until(lambda: s.armed, HEARTBEAT_WAIT_S)
            continue
        # Pause setpoints before sending: one arriving after the takeoff aborts it.
        state.sent = True
        on_sending()
        await asyncio.sleep(0)
        result = await s.takeoff(at.altitude_m)
        if result == mav.MAV_RESULT_ACCEPTED:
            state.accepted_t_s = time.monotonic()
            log.info("takeoff accepted", altitude_m=at.altitude_m)
        else:
            state.sent = False
            refused("takeoff", result)
            await asyncio.sleep(at.retry_interval_s)
