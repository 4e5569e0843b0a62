"""Issue 23: the speed an airframe really holds. With drag that caps the simulated vehicle
at 9.5 m/s and controller.speed_mps 12, flyer measures the speed it holds and flies
Appendix A's turn with it, so the flown turn is coordinated.

Judged on the flight's own records: the vehicle's track (its true velocity, on its own
clock) and the bank the hands commanded at the same monotonic instants; never on how long
anything took on the machine's clock.
"""

import asyncio
import math

import pytest

from flyer.config import G_MPS2
from flyer.daemon import Daemon, Phase
from flyer.link.url import parse_link_url
from flyer.sim.vehicle import SimVehicle

TOP_SPEED_MPS = 9.5  # terminal velocity 9.5 at ANGLE_MAX 45 (the sim profile): 9.5 m/s
STEADY_BANK_DEG = 2.0  # a bank that moved less than this over the last second is steady
MIN_BANK_DEG = 8.0


def _drag_config(make_config, *, sustained: bool):
    return make_config(
        sim={"drag": {"terminal_velocity_mps": TOP_SPEED_MPS}},
        controller={"speed_mps": 12, "sustained_speed": sustained},
        # long straights between the loops: the legs the sustained speed is measured on
        inputs={"paddles": {"scripted": {"separation_m": 180, "centre_east_m": 40}}},
    )


async def _fly(cfg, steer_s: float):
    vehicle = SimVehicle(cfg.sim, parse_link_url("udpin:127.0.0.1:0"), track_hz=20.0)
    vtask = asyncio.create_task(vehicle.run())
    await asyncio.wait_for(vehicle.ready.wait(), 5)
    daemon = Daemon(cfg, link_url=parse_link_url(f"udpout:127.0.0.1:{vehicle.local_port}"))
    banks: list[tuple[float, float]] = []  # (monotonic s, the bank the hands commanded)
    step = daemon.controller.step

    def recording_step(x):
        out = step(x)
        c = daemon.controller
        if x.phase == Phase.STEER and out.person:
            bound = c.authority.max_bank_rad if c.authority else c.max_bank_rad
            banks.append((x.now_s, max(-bound, min(bound, out.reference.roll_rad))))
        return out

    daemon.controller.step = recording_step
    stop = asyncio.Event()
    task = asyncio.create_task(daemon.run(stop))
    try:
        for _ in range(1200):  # up to 60 s to take off
            if daemon.phase == Phase.STEER and daemon.takeoff.done:
                break
            assert not task.done(), task.result()
            await asyncio.sleep(0.05)
        t0 = vehicle.truth().t_s
        while vehicle.truth().t_s - t0 < steer_s:  # the vehicle's own clock
            assert not task.done(), task.result()
            await asyncio.sleep(0.2)
    finally:
        stop.set()
        summary = await asyncio.wait_for(task, 10)
        vtask.cancel()
    return summary, list(vehicle.track), banks, t0


def _bank_at(banks, t_s):
    """The newest commanded bank at or before t_s (banks are in time order)."""
    lo, hi = 0, len(banks)
    while lo < hi:
        mid = (lo + hi) // 2
        if banks[mid][0] <= t_s:
            lo = mid + 1
        else:
            hi = mid
    return banks[lo - 1][1] if lo else math.nan


def _turn_ratio(track, banks, since_s):
    """Measured lateral acceleration over g tan(commanded bank), over the steady turns."""
    lateral = wanted = 0.0
    n = 0
    for prev, here, nxt in zip(track, track[1:], track[2:], strict=False):
        if here.t_s < since_s or here.landed:
            continue
        bank = _bank_at(banks, here.t_s)
        before = _bank_at(banks, here.t_s - 1.0)
        if not (abs(math.degrees(bank)) > MIN_BANK_DEG
                and abs(math.degrees(bank - before)) < STEADY_BANK_DEG):
            continue
        dt = nxt.t_s - prev.t_s
        an, ae = (nxt.vn_mps - prev.vn_mps) / dt, (nxt.ve_mps - prev.ve_mps) / dt
        v = math.hypot(here.vn_mps, here.ve_mps)
        lat = (here.vn_mps * ae - here.ve_mps * an) / v  # right positive, as the bank
        lateral += math.copysign(1.0, bank) * lat
        wanted += G_MPS2 * math.tan(abs(bank))
        n += 1
    assert n > 100, f"only {n} samples in steady turns"
    return lateral / wanted, n


def _straight_speeds(track, since_s):
    return sorted(math.hypot(s.vn_mps, s.ve_mps) for s in track
                  if s.t_s > since_s and abs(s.yaw_rate_rps) < 0.05)  # fmt: skip


@pytest.mark.parametrize("sustained", [True, False])
async def test_the_turn_is_coordinated_at_the_speed_the_vehicle_holds(make_config, sustained):
    cfg = _drag_config(make_config, sustained=sustained)
    summary, track, banks, t0 = await _fly(cfg, steer_s=70.0)
    held = summary["speed_sustained_mps"]
    straight = _straight_speeds(track, t0 + 10.0)
    flown = straight[len(straight) // 2]
    assert held is not None, summary
    # the speed the vehicle holds, measured either way (the switch only decides the turn)
    assert abs(held - flown) <= 0.05 * flown, (held, flown)
    assert flown < 0.85 * cfg.controller.speed_mps  # the drag binds: 9.5 of the 12 sent
    ratio, n = _turn_ratio(track, banks, t0 + 10.0)
    print(f"sustained {sustained}: held {held} m/s, straight median {flown:.2f}, "
          f"lateral / g tan(bank) {ratio:.3f} over {n} samples, speed {summary['speed_mps']}")
    if sustained:
        assert abs(ratio - 1.0) <= 0.10
    else:  # the paper's v = 12: the turn is off by about the speed ratio 9.5 / 12
        assert ratio < 0.90
        assert abs(ratio - flown / cfg.controller.speed_mps) < 0.08
