"""The one place that picks the simulated vehicle's autopilot (`sim.autopilot`)."""

from __future__ import annotations

from typing import Any

from flyer.config import SimConfig
from flyer.link.url import LinkUrl
from flyer.sim.vehicle import SimVehicle


def make_sim_vehicle(cfg: SimConfig, link_url: LinkUrl, **options: Any) -> SimVehicle:
    """ArduCopter (flyer/sim/vehicle.py) or PX4 (flyer/sim/px4.py), by `cfg.autopilot`."""
    if cfg.autopilot == "px4":
        from flyer.sim.px4 import Px4SimVehicle

        return Px4SimVehicle(cfg, link_url, **options)
    return SimVehicle(cfg, link_url, **options)


__all__ = ["make_sim_vehicle"]
