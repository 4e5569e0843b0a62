"""Fault injection against the simulated vehicle: the daemon survives each fault, the
right failsafe engages within its timeout, and the flight resumes as designed."""

import asyncio
import math

import pytest
from pymavlink.dialects.v20 import ardupilotmega as mav

from flyer.daemon import Phase
from flyer.latest import Latest


class Deaf(Latest):
    """A paddle holder that hears nothing more: the device went silent."""

    def __init__(self, last: Latest) -> None:
        super().__init__()
        self.value, self.t_s, self.count = last.value, last.t_s, last.count

    def put(self, value, t_s):
        pass


async def steering(flight, seconds: float = 1.0):
    await flight.until(lambda: flight.daemon.phase == Phase.STEER, 20, "steering")
    t0 = flight.vehicle.truth().t_s
    await flight.until(
        lambda: flight.vehicle.truth().t_s - t0 > seconds, seconds + 10, "steering a while"
    )


def kinds(summary):
    return [f["kind"] for f in summary["failsafes"]]


def received_between(vehicle, t0, t1):
    return [r for r in vehicle.setpoints if t0 <= r.t_rx_s < t1]


@pytest.mark.parametrize("mode", ["attitude", "angular_velocity"])
async def test_paddles_silent_levels_then_hovers_then_resumes(fly, make_config, mode):
    # in angular_velocity mode, hands at rest would HOLD the last bank: level must reset it
    flight = await fly(make_config(controller={"mode": mode}))
    await steering(flight)
    daemon, vehicle = flight.daemon, flight.vehicle
    real = daemon.paddles
    daemon.paddles = Deaf(real)  # the paddles go silent
    t_cut = vehicle.truth().t_s
    await asyncio.sleep(4.0)
    daemon.paddles = real
    t_back = vehicle.truth().t_s
    await asyncio.sleep(1.0)
    summary = await flight.finish()

    assert len(summary["failsafes"]) >= 2, summary["failsafes"]
    lost, hover = summary["failsafes"][0], summary["failsafes"][1]
    assert (lost["kind"], hover["kind"]) == ("input_lost", "input_hover")
    # engaged within their timeouts (200 ms and 3 s), one tick of slack and loop noise
    t0 = daemon.started_s
    assert 0.15 <= lost["started_s"] - (t_cut - t0) < 0.5, lost  # last sample up to 20 ms before
    assert 2.95 <= hover["started_s"] - (t_cut - t0) < 3.4, hover
    # 0.3 .. 2.9 s after the cut: hands level (straight on at 12 m/s, no turn)
    level = received_between(vehicle, t_cut + 0.4, t_cut + 2.9)
    assert level and all(r.yaw_rate_rps == 0.0 and r.vy_mps == 0.0 for r in level)
    assert all(abs(math.hypot(r.vx_mps, r.vz_mps) - 12.0) < 1e-3 or r.vz_mps != 0 for r in level)
    # 3.2 s .. the return: hover
    hovering = received_between(vehicle, t_cut + 3.2, t_back)
    assert hovering and all(r.vx_mps == r.vy_mps == r.vz_mps == 0.0 for r in hovering)
    # after the return: the person flies again (speed v, turning)
    after = received_between(vehicle, t_back + 0.3, t_back + 1.0)
    assert after and any(math.hypot(r.vx_mps, r.vy_mps) > 5 for r in after)
    assert hover["duration_s"] < 1.5


async def test_telemetry_blackout_eases_the_platform_and_keeps_streaming(fly, make_config):
    flight = await fly(make_config())
    await steering(flight, 2.0)
    daemon, vehicle = flight.daemon, flight.vehicle
    t_cut = vehicle.truth().t_s
    vehicle.pause_telemetry(5.0)
    await asyncio.sleep(2.5)
    during = daemon.feedback.value
    assert daemon.failsafes.telemetry_lost
    assert daemon.status()["link"] == "LINK LOST"
    await asyncio.sleep(4.0)
    summary = await flight.finish()

    (ep,) = [f for f in summary["failsafes"] if f["kind"] == "telemetry_lost"]
    t0 = daemon.started_s
    assert 0.9 <= ep["started_s"] - (t_cut - t0) < 1.6
    assert 4.0 <= ep["duration_s"] <= 5.0
    # what the person felt 2.5 s into the blackout: the fan off, platform easing to level
    assert during.fan_duty == 0.0
    assert abs(during.platform_roll_rad) < math.radians(25) and abs(during.platform_pitch_rad) < 0.5
    # setpoints kept streaming at ~30 Hz through it (loose: a shared machine)
    streamed = received_between(vehicle, t_cut + 0.5, t_cut + 4.5)
    assert 100 <= len(streamed) <= 130
    assert not daemon.failsafes.telemetry_lost


async def test_kill_switch_hovers_now_and_gives_back(fly, make_config):
    flight = await fly(make_config())
    await steering(flight)
    daemon, vehicle = flight.daemon, flight.vehicle
    daemon.engage_kill()
    t_kill = vehicle.truth().t_s
    await asyncio.sleep(1.0)
    daemon.release_kill()
    t_back = vehicle.truth().t_s
    await asyncio.sleep(0.8)
    summary = await flight.finish()
    assert "kill_switch" in kinds(summary)
    held = received_between(vehicle, t_kill + 0.1, t_back)
    assert held and all(r.vx_mps == r.vy_mps == r.vz_mps == r.yaw_rate_rps == 0 for r in held)
    after = received_between(vehicle, t_back + 0.2, t_back + 0.8)
    assert after and all(r.vx_mps > 1 for r in after)


async def test_vehicle_reboot_is_survived_and_telemetry_asked_again(fly, make_config):
    flight = await fly(make_config())
    await steering(flight)
    daemon, vehicle = flight.daemon, flight.vehicle
    t_reboot = vehicle.truth().t_s
    vehicle.reboot(down_s=4.0)
    await flight.until(lambda: daemon.phase == Phase.HOLD, 8, "hold after the reboot")
    await asyncio.sleep(6.0)
    summary = await flight.finish()
    assert not flight.task.exception() if flight.task.done() else True
    asks = [c for c in vehicle.commands
            if c.t_rx_s > t_reboot and c.command == mav.MAV_CMD_SET_MESSAGE_INTERVAL]
    assert asks, "telemetry not requested again after the reboot"
    assert "telemetry_lost" in kinds(summary)
    # back on the ground, disarmed, not GUIDED: nothing sent to it
    late = [r for r in vehicle.setpoints if r.t_rx_s > t_reboot + 5.0]
    assert late == []


async def test_diving_pilot_is_held_near_the_floor(fly, make_config):
    cfg = make_config(inputs={"paddles": {"scripted": {"dive": True}}})
    flight = await fly(cfg)
    await steering(flight, 15.0)
    summary = await flight.finish()
    track = [s for s in flight.vehicle.track if s.t_s > flight.vehicle.truth().t_s - 12.0]
    lowest = min(s.altitude_m for s in track)
    floor = cfg.safety.floor_m
    print(f"diving pilot: lowest {lowest:.2f} m, floor {floor} m")
    assert lowest >= floor - 3.0
    assert lowest < floor  # it did dive below: the floor held it, not the pilot
    assert summary["failsafes"] == []
