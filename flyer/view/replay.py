"""`flyer replay FLIGHT --view`: a recorded flight in the same pages, with a time slider.

The server is the live one (flyer.view.server) with no frame function: the page gets the
scene over the WebSocket, sees `mode: replay`, and fetches /timeline.json, the flight's
frames (flyer.records.replay.flight_timeline), which it plays at 1x or seeks with the
slider. Nothing is pushed; nothing reaches a vehicle (there is none).
"""

from __future__ import annotations

from typing import Any

from flyer.config import Config, ConfigError, config_from_data
from flyer.view.server import ViewServer
from flyer.view.state import scene_of


def replay_config(data: dict[str, Any]) -> Config:
    """The flight's own config where it still validates; the defaults otherwise (a flight
    recorded by another flyer version still replays, with the default fence and floor)."""
    try:
        return config_from_data(data)
    except (ConfigError, ValueError, TypeError):
        return Config()


def make_replay_server(
    timeline: dict[str, Any], cfg_data: dict[str, Any], host: str, port: int, *,
    course: Any = None, title: str = "",
) -> ViewServer:
    cfg = replay_config(cfg_data)
    scene = scene_of(cfg, mode="replay", course=course, title=title,
                     duration_s=timeline.get("duration_s"))
    return ViewServer(host, port, rate_hz=1.0, scene=lambda: scene, frame=None,
                      timeline=lambda: timeline)
