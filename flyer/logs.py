"""structlog set-up: human-readable on a terminal, JSON lines with a flag.

Only the command-line entry point calls `configure`; the library never configures
logging by itself.
"""

from __future__ import annotations

import logging
import re
import sys
from typing import TextIO

import structlog

LEVELS = {"debug": logging.DEBUG, "info": logging.INFO, "warning": logging.WARNING,
          "error": logging.ERROR}  # fmt: skip


def configure(level: str = "info", json_logs: bool = False, stream: TextIO | None = None) -> None:
    stream = stream or sys.stderr
    renderer: structlog.typing.Processor
    if json_logs:
        renderer = structlog.processors.JSONRenderer()
    else:
        renderer = structlog.dev.ConsoleRenderer(colors=stream.isatty(), pad_event_to=24)
    structlog.configure(
        processors=[
            structlog.processors.add_log_level,
            structlog.processors.TimeStamper(fmt="iso", utc=True),
            structlog.processors.format_exc_info,
            renderer,
        ],
        wrapper_class=structlog.make_filtering_bound_logger(LEVELS.get(level, logging.INFO)),
        logger_factory=structlog.PrintLoggerFactory(stream),
        cache_logger_on_first_use=False,
    )


# The autopilot parameters a log line shows raw, in their own units (ArduPilot's and PX4's
# parameter docs): cm/s under an m/s key reads as a bug unless the unit is said.
PARAM_UNITS = {
    "WPNAV_SPEED": "cm/s", "WPNAV_SPEED_UP": "cm/s", "WPNAV_SPEED_DN": "cm/s",
    "WPNAV_ACCEL": "cm/s/s", "WPNAV_ACCEL_Z": "cm/s/s", "ANGLE_MAX": "cdeg",
    "ATC_SLEW_YAW": "cdeg/s", "GUID_TIMEOUT": "s", "PSC_JERK_XY": "m/s/s/s",
    "MPC_XY_VEL_MAX": "m/s", "MPC_Z_VEL_MAX_UP": "m/s", "MPC_Z_VEL_MAX_DN": "m/s",
    "MPC_ACC_HOR_MAX": "m/s/s", "MPC_TILTMAX_AIR": "deg", "MC_YAWRATE_MAX": "deg/s",
    "COM_OF_LOSS_T": "s",
}
_RAW = re.compile(r"\b([A-Z][A-Z0-9_]+)( ?(?:=|>=) ?)(-?[0-9.]+(?:e[-+]?[0-9]+)?)(?![0-9.])")


def with_param_units(text: str) -> str:
    """'WPNAV_ACCEL=1000' -> 'WPNAV_ACCEL=1000 cm/s/s' (and 'X >= 969'), for the parameters
    whose unit is known; everything else as it was."""

    def unit(m: re.Match[str]) -> str:
        u = PARAM_UNITS.get(m.group(1))
        return m.group(0) if u is None else f"{m.group(0)} {u}"

    return _RAW.sub(unit, text)
