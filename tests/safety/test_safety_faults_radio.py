"""Fault injection through the emulated SiK radio: 0, 25 and 50 % of its air packets lost.

The daemon runs as `flyer run` does with `vehicle.link: sim` and `sim.radio.enabled`
(Daemon._start_vehicle_link puts the radio relay between flyer and the SimVehicle), so
every byte either way crosses the radio model. Each case flies ~15 s of the scripted
figure-8 and checks what the person and the vehicle would notice: the daemon lives, it
measures the loss it is given, `telemetry_lost` engages exactly when a telemetry gap
passes the 1 s timeout (gaps measured here, at the daemon's receive side), the vehicle
obeys the setpoints that got through and flies the figure-8, and no other failsafe
shows up in the summary.
"""

import asyncio
import contextlib
import itertools
import math
import time
from collections.abc import Callable
from dataclasses import replace
from typing import Any

from pymavlink.dialects.v20 import ardupilotmega as mav

from flyer.daemon import Daemon, Phase
from flyer.latest import Latest
from flyer.messages import PaddleSample
from flyer.sim.vehicle import CopterMode

TELEMETRY = ("ATTITUDE", "LOCAL_POSITION_NED", "GLOBAL_POSITION_INT")  # what resets the age
FLIGHT_S = 15.0
NAN_S = 2.0  # paddle samples with a NaN angle


async def _fly_through_radio(
    cfg: Any, fault: Callable[[Daemon], Any] | None = None
) -> tuple[Daemon, dict[str, Any], list[float], float, float]:
    """Fly FLIGHT_S seconds after steering starts, with `fault(daemon)` injected half
    way; returns daemon, summary, telemetry arrival times (monotonic s), when steering
    started and when the fault was injected."""
    daemon = Daemon(cfg)
    arrivals: list[float] = []
    on_packet = daemon._on_packet

    def tap(msg: Any, t_rx_s: float) -> None:  # the daemon's own hook, observed
        if msg.get_srcSystem() == cfg.vehicle.target_system and msg.get_type() in TELEMETRY:
            arrivals.append(t_rx_s)
        on_packet(msg, t_rx_s)

    daemon._on_packet = tap  # type: ignore[method-assign]
    stop = asyncio.Event()
    task = asyncio.create_task(daemon.run(stop))
    try:
        t_end = time.monotonic() + 40.0
        while daemon.phase != Phase.STEER:
            assert not task.done(), task.result()
            assert time.monotonic() < t_end, f"never steered: phase {daemon.phase}"
            await asyncio.sleep(0.05)
        t_steer = time.monotonic()
        await asyncio.sleep(FLIGHT_S / 2)
        t_fault = time.monotonic()
        if fault is not None:
            assert daemon.phase == Phase.STEER, daemon.phase
            fault(daemon)
        await asyncio.sleep(FLIGHT_S / 2)
        assert not task.done(), "the daemon ended on its own"
        stop.set()
        summary = await asyncio.wait_for(task, 5.0)
    finally:
        stop.set()
        if not task.done():
            task.cancel()
            with contextlib.suppress(asyncio.CancelledError, Exception):
                await task
    return daemon, summary, arrivals, t_steer, t_fault


CASES = [(0, 0.0), (25, 0.0), (50, 0.0), (25, 2.5)]  # (radio loss %, telemetry blackout s)
TAKEOVER_LOSS_PCT = 25


def _radio_config(make_config: Callable[..., Any], loss_pct: float, seed: int) -> Any:
    return make_config(
        vehicle={"link": "sim", "telemetry_hz": 10},  # configs/sim-radio.yaml's rate
        sim={"radio": {"enabled": True, "loss_pct": loss_pct, "seed": seed}},
    )


def _blackout(seconds: float) -> Callable[[Daemon], Any] | None:
    if not seconds:
        return None
    return lambda d: d.sim.pause_telemetry(seconds)  # the vehicle sends nothing at all


async def test_radio_loss_0_25_50_pct_is_measured_flown_through_and_failsafed_only_when_due(
    make_config,
):
    """The four cases, and the safety pilot taking over through a lossy radio, fly at
    once (five daemons, radios and vehicles on loopback: a fifth of the wall time); each
    is checked on its own figures."""
    cfgs = [_radio_config(make_config, loss, 5 + i) for i, (loss, _) in enumerate(CASES)]
    takeover_cfg = _radio_config(make_config, TAKEOVER_LOSS_PCT, 11)
    nan_cfg = _radio_config(make_config, 0, 12)
    *flights, takeover, nan = await asyncio.gather(
        *(_fly_through_radio(cfg, _blackout(b)) for cfg, (_, b) in zip(cfgs, CASES, strict=True)),
        _fly_through_radio(takeover_cfg, lambda d: d.sim.set_mode_by_pilot(CopterMode.LOITER)),
        _fly_through_radio(nan_cfg, _poison_paddles),
    )
    for cfg, (loss, blackout), flight in zip(cfgs, CASES, flights, strict=True):
        _check(cfg, loss, blackout, *flight)
    _check_takeover(takeover_cfg, *takeover)
    _check_nan_paddles(nan_cfg, *nan)


class _NanPaddles:
    """The paddle holder as the tick sees it, with the left angle NaN (a broken sensor
    read as NaN by a backend): fresh samples, on time, unusable."""

    def __init__(self, real: Latest[PaddleSample]) -> None:
        self.real = real

    def __getattr__(self, name: str) -> Any:  # t_s, value, count, put, age_s: the real ones
        return getattr(self.real, name)

    def fresh(self, now_s: float, max_age_s: float) -> PaddleSample | None:
        sample = self.real.fresh(now_s, max_age_s)
        return None if sample is None else replace(sample, left_deg=math.nan)


def _poison_paddles(daemon: Daemon) -> None:
    real = daemon.paddles
    daemon.paddles = _NanPaddles(real)  # type: ignore[assignment]
    daemon.rejected_before = daemon.hands.rejected_samples  # type: ignore[attr-defined]

    def heal() -> None:
        daemon.rejected_during = daemon.hands.rejected_samples  # type: ignore[attr-defined]
        daemon.paddles = real

    asyncio.get_running_loop().call_later(NAN_S, heal)


def _check_nan_paddles(
    cfg: Any, daemon: Daemon, summary: dict[str, Any], arrivals: list[float],
    t_steer: float, t_nan: float,
) -> None:  # fmt: skip
    """NaN in the paddle samples for NAN_S: every setpoint stays finite, the drone flies
    hands level (straight on at v) and the samples are counted as rejected; no failsafe
    (they arrive on time); the person steers again once the sensor heals."""
    vehicle = daemon.sim
    rejected = daemon.rejected_during - daemon.rejected_before  # type: ignore[attr-defined]
    figures = (f"NaN paddles for {NAN_S} s: {rejected} samples rejected by the hands "
               f"mapping, failsafes {summary['failsafes']}")  # fmt: skip
    print(figures)
    assert all(
        math.isfinite(v)
        for r in vehicle.setpoints
        for v in (r.vx_mps, r.vy_mps, r.vz_mps, r.yaw_rate_rps)
    ), figures
    during = [r for r in vehicle.setpoints if t_nan + 0.4 < r.t_rx_s < t_nan + NAN_S]
    assert len(during) > 15 * (NAN_S - 0.4), figures
    assert all(r.yaw_rate_rps == 0.0 and r.vy_mps == 0.0 for r in during), figures
    assert all(abs(math.hypot(r.vx_mps, r.vz_mps) - 12.0) < 1e-3 for r in during), figures
    assert rejected >= 0.8 * 30 * NAN_S, figures  # about every 30 Hz tick of it
    assert summary["failsafes"] == [], figures
    after = [r for r in vehicle.setpoints if r.t_rx_s > t_nan + NAN_S + 0.5]
    assert after and any(abs(r.yaw_rate_rps) > 0.05 for r in after), figures


def _check_takeover(
    cfg: Any, daemon: Daemon, summary: dict[str, Any], arrivals: list[float],
    t_steer: float, t_switch: float,
) -> None:  # fmt: skip
    """The safety pilot flips to LOITER mid-flight, heartbeats crossing a 25 % lossy radio:
    flyer sees it on the next heartbeat that gets through, stops steering and sending,
    lists `left_guided`, and never asks for GUIDED back."""
    vehicle, t0 = daemon.sim, daemon.started_s
    left = [f for f in summary["failsafes"] if f["kind"] == "left_guided"]
    figures = f"takeover at {TAKEOVER_LOSS_PCT} % loss: failsafes {summary['failsafes']}"
    assert len(left) == 1, figures
    seen_after_s = t0 + left[0]["started_s"] - t_switch
    print(f"{figures}; left_guided {seen_after_s:.3f} s after the switch")
    # heartbeats at 1 Hz, each lost with p = 0.25: six in a row lost is 0.02 %
    assert 0.0 < seen_after_s < 6.5, figures
    assert {f["kind"] for f in summary["failsafes"]} <= {"left_guided", "telemetry_lost"}, figures
    # nothing at all once it saw LOITER: a hold would override GUIDED's sub-modes too
    after = [r for r in vehicle.setpoints if r.t_rx_s > t_switch + seen_after_s + 0.5]
    assert after == [], figures
    set_mode = [c for c in vehicle.commands
                if c.t_rx_s > t_switch and c.command in (mav.MAV_CMD_DO_SET_MODE, 11)]  # fmt: skip
    assert set_mode == [] and vehicle.custom_mode == CopterMode.LOITER, figures


def _check(
    cfg: Any, loss_pct: float, blackout_s: float,
    daemon: Daemon, summary: dict[str, Any], arrivals: list[float], t_steer: float,
    t_fault: float,
) -> None:  # fmt: skip
    vehicle, radio = daemon.sim, summary["radio_emulator"]
    timeout_s = cfg.vehicle.telemetry_timeout_s
    gaps = [b - a for a, b in itertools.pairwise(arrivals)]
    max_gap_s = max(gaps)
    kinds = [f["kind"] for f in summary["failsafes"]]
    up, down = radio["ground_to_air"], radio["air_to_ground"]
    up_lost = 100.0 * up["air_packets_lost"] / max(1, up["air_packets"])
    down_lost = 100.0 * down["air_packets_lost"] / max(1, down["air_packets"])
    steer = [r for r in vehicle.setpoints if r.t_rx_s > t_steer + 1.0]
    obeyed = [r for r in steer if r.obeyed]
    figures = (
        f"radio loss {loss_pct} %, blackout {blackout_s} s: "
        f"measured loss_pct {summary['loss_pct']} "
        f"(air packets lost up {up_lost:.1f} % of {up['air_packets']} / "
        f"down {down_lost:.1f} % of {down['air_packets']}), "
        f"telemetry max gap {max_gap_s * 1e3:.0f} ms, gaps > {timeout_s} s: "
        f"{sum(g > timeout_s for g in gaps)}, failsafes {summary['failsafes']}, "
        f"setpoints received {len(steer)} / obeyed {len(obeyed)} "
        f"in {FLIGHT_S - 1:.0f} s, rtt {summary['rtt_ms']}"
    )
    print(figures)

    # the loss it measured (MAVLink sequence gaps of the vehicle) is the loss it was given
    assert summary["loss_pct"] is not None, figures
    # The radio draws each air packet's loss: a binomial draw over a few hundred packets,
    # allowed 4 sigma (and 3 points) around the setting, so a fair draw does not fail.
    for n in (up["air_packets"], down["air_packets"]):
        assert n > 100, figures
    p = loss_pct / 100.0
    tol_up, tol_down = (3.0 + 400.0 * math.sqrt(p * (1 - p) / n)
                        for n in (up["air_packets"], down["air_packets"]))  # fmt: skip
    assert abs(up_lost - loss_pct) < tol_up and abs(down_lost - loss_pct) < tol_down, figures
    # flyer's own measure (the vehicle's MAVLink sequence gaps) follows the draw it got
    assert abs(summary["loss_pct"] - down_lost) < 7.0, figures
    # telemetry_lost when, and only when, a gap passed the timeout: each long gap has an
    # episode from (last arrival + timeout) to the next arrival, and each episode a gap
    # (a 30 Hz tick of slack and a shared machine's scheduling either side)
    t0 = daemon.started_s
    episodes = [(t0 + f["started_s"], t0 + f["started_s"] + f["duration_s"])
                for f in summary["failsafes"] if f["kind"] == "telemetry_lost"]  # fmt: skip
    long_gaps = [(a, b) for a, b in itertools.pairwise(arrivals)
                 if b - a > timeout_s + 0.15]  # fmt: skip
    for a, b in long_gaps:
        assert any(
            0.0 <= start - (a + timeout_s) < 0.2 and -0.05 < end - b < 0.2
            for start, end in episodes
        ), (a, b, figures)
    for start, end in episodes:
        assert any(
            b - a > timeout_s - 0.1 and a < start < b + 0.05
            for a, b in itertools.pairwise(arrivals)
        ), (start, end, figures)
    if blackout_s:  # the blackout is one gap, one episode of about its length less 1 s
        assert len(long_gaps) == len(episodes) == 1, figures
        ((start, end),) = episodes
        assert blackout_s - timeout_s - 0.3 < end - start < blackout_s - timeout_s + 0.5, figures
        print(
            f"blackout {blackout_s} s: telemetry_lost {start - long_gaps[0][0]:.3f} s after "
            f"the last telemetry, for {end - start:.3f} s"
        )
    # nothing else was needed: the paddles are scripted, the figure-8 is inside the fence,
    # nobody touched the mode switch
    assert set(kinds) <= {"telemetry_lost"}, figures
    # the setpoints that crossed the radio reached a vehicle in GUIDED that took them:
    # about (100 - loss) % of 30 Hz
    expected = 30.0 * (FLIGHT_S - 1.0) * (1.0 - loss_pct / 100.0)
    assert 0.6 * expected < len(steer) < 1.3 * expected + 30, figures
    assert len(obeyed) >= 0.95 * len(steer), figures
    # ... and it flew the person's figure-8: at speed, turning both ways
    track = [s for s in vehicle.track if s.t_s > t_steer + 3.0]
    speeds = [math.hypot(s.vn_mps, s.ve_mps) for s in track]
    assert sorted(speeds)[len(speeds) // 2] > 8.0, figures
    turns = [r.yaw_rate_rps for r in obeyed]
    assert max(turns) > 0.1 and min(turns) < -0.1, figures
    assert min(s.altitude_m for s in track) > cfg.safety.floor_m - 3.0, figures
