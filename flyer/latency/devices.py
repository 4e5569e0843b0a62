"""The emulated radios `flyer latency-test --radio` knows, by name, at published settings.

- `sik`: a 3DR/SiK radio at the firmware's defaults (ArduPilot/SiK
  Firmware/radio/parameters.c: SERIAL_SPEED 57, AIR_SPEED 64, MAX_WINDOW 131, ECC 0).
- `sik-low-latency`: the same with MAX_WINDOW 33 ms on both radios, the firmware's one
  setting that shortens the TDM round (the firmware has no named low-latency mode).
- `xbee-pro`: XBee-PRO 802.15.4 at Digi's factory settings (flyer.latency.xbee).
- `xbee-wifi`: XBee Wi-Fi S6B at the drone, the laptop's own Wi-Fi at the ground.

Every device's serial line runs at 57600 baud, the rate a MAVLink autopilot's telemetry
port runs at by default (SiK's own default, ArduPilot's SERIALn_BAUD 57). The XBees
ship at 9600 (BD 3): `--baud 9600` shows what that does (the feedback alone then needs
more than the line carries above 17 Hz).
"""

from __future__ import annotations

import dataclasses
from collections.abc import Callable
from typing import Any

from flyer.latency.radio import RadioParams
from flyer.latency.xbee import xbee_pro, xbee_wifi

DEVICES: dict[str, Callable[[], Any]] = {
    "sik": RadioParams,
    "sik-low-latency": lambda: RadioParams(max_window_ms=33.0),
    "xbee-pro": xbee_pro,
    "xbee-wifi": xbee_wifi,
}
LABELS = {
    "sik": "3DR/SiK radio (stock)",
    "sik-low-latency": "3DR/SiK radio, MAX_WINDOW 33",
    "xbee-pro": "XBee-PRO 802.15.4",
    "xbee-wifi": "XBee Wi-Fi",
}


def parse_devices(text: str) -> list[str]:
    names = [n.strip() for n in text.split(",") if n.strip()]
    if not names:
        raise ValueError(f"give at least one of {', '.join(DEVICES)}")
    for name in names:
        if name not in DEVICES:
            raise ValueError(f"unknown radio {name!r}: one of {', '.join(DEVICES)}")
    if len(set(names)) != len(names):
        raise ValueError("each radio once")
    return names


def device_params(name: str, overrides: dict[str, Any]) -> tuple[Any, list[str]]:
    """The device's parameters with the `overrides` it has; and those it does not have."""
    params = DEVICES[name]()
    fields = {f.name for f in dataclasses.fields(params)}
    used = {k: v for k, v in overrides.items() if k in fields}
    unused = sorted(set(overrides) - fields)
    return (dataclasses.replace(params, **used) if used else params), unused
