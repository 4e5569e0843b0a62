"""A recorded flight's track from its MAVLink messages, for scoring and plots.

From the vehicle's LOCAL_POSITION_NED (x north, y east, z down, metres from the EKF
origin, which ArduPilot sets at its first GPS fix: not home, which it sets at arming),
moved to home by the HOME_POSITION message's own x, y, z (home from the origin, NED) when
the record has one; or, where a record has no LOCAL_POSITION_NED, GLOBAL_POSITION_INT
(latitude, longitude, altitude above home) projected to metres about home: the
HOME_POSITION message if the record has one, else the first fix. Samples are (t_s since
the first sample, north_m, east_m, alt_m up).

Pure: messages come in as (UNIX seconds, message) pairs, read by attribute name (pymavlink
messages, or anything with the same fields); nothing here opens a file.
"""

from __future__ import annotations

import math
from collections.abc import Iterable
from dataclasses import dataclass
from typing import Any

# ArduPilot's Location: metres per 1e-7 degree of latitude (LATLON_TO_M, WGS-84 equator).
LATLON_TO_M = 0.011131884502145034
MAX_COORD_M = 100_000.0  # farther from home than this is not a course flight: rejected
LINK_SENT = 3  # flyer.records.tlog's link number of what flyer itself sent
TRACK_TYPES = ("LOCAL_POSITION_NED", "GLOBAL_POSITION_INT", "HOME_POSITION")

Sample = tuple[float, float, float, float]


@dataclass(frozen=True, slots=True)
class FlightTrack:
    samples: tuple[Sample, ...]  # (t_s since start_unix_s, north_m, east_m, alt_m)
    source: str  # the message type the track comes from ("" when there is none)
    start_unix_s: float  # UNIX time of the first sample (NaN when there is none)
    # what the metres are about: "HOME_POSITION" (home), "EKF origin", "first fix"
    reference: str
    rejected: int  # samples dropped: non-finite, absurd, or going back in time

    @property
    def duration_s(self) -> float:
        return self.samples[-1][0] - self.samples[0][0] if self.samples else 0.0


def _finite(*values: float) -> bool:
    return all(isinstance(v, int | float) and math.isfinite(v) for v in values)


def _sender(msg: Any) -> int | None:
    try:
        return int(msg.get_srcSystem())
    except (AttributeError, TypeError, ValueError):
        return None


def track_from_messages(
    messages: Iterable[tuple[float, Any]], system: int | None = 1, prefer: str = "local"
) -> FlightTrack:
    """The track of vehicle `system` (None: any sender) from (UNIX s, message) pairs.

    `prefer` "local" takes LOCAL_POSITION_NED when there are at least two samples of
    it, "global" takes GLOBAL_POSITION_INT when there are; either falls back to the other.
    """
    local: list[tuple[float, float, float, float]] = []
    fixes: list[tuple[float, int, int, float]] = []  # t, lat_e7, lon_e7, relative alt m
    home: tuple[int, int] | None = None
    home_local: tuple[float, float, float] | None = None  # home from the EKF origin, NED m
    rejected = 0
    for t_unix_s, msg in messages:
        if getattr(msg, "_link", 0) == LINK_SENT:
            continue  # what flyer sent is not where the vehicle was
        if system is not None and _sender(msg) != system:
            continue
        kind = msg.get_type()
        try:
            if kind == "LOCAL_POSITION_NED":
                n, e, d = float(msg.x), float(msg.y), float(msg.z)
                if _finite(t_unix_s, n, e, d) and max(abs(n), abs(e), abs(d)) <= MAX_COORD_M:
                    local.append((float(t_unix_s), n, e, -d))
                else:
                    rejected += 1
            elif kind == "GLOBAL_POSITION_INT":
                lat, lon, rel = int(msg.lat), int(msg.lon), float(msg.relative_alt) / 1000.0
                if (_finite(t_unix_s, rel) and abs(lat) <= 900_000_000
                        and abs(lon) <= 1_800_000_000 and (lat, lon) != (0, 0)):
                    fixes.append((float(t_unix_s), lat, lon, rel))
                else:
                    rejected += 1  # (0, 0) is "no fix" on ArduPilot
            elif kind == "HOME_POSITION" and home is None:
                lat, lon = int(msg.latitude), int(msg.longitude)
                if abs(lat) <= 900_000_000 and abs(lon) <= 1_800_000_000 and (lat, lon) != (0, 0):
                    home = (lat, lon)
                    hn, he, hd = float(msg.x), float(msg.y), float(msg.z)
                    if _finite(hn, he, hd) and max(abs(hn), abs(he), abs(hd)) <= MAX_COORD_M:
                        home_local = (hn, he, hd)
        except (AttributeError, TypeError, ValueError, OverflowError):
            rejected += 1
    use_local = len(local) >= 2 if prefer == "local" else len(fixes) < 2 <= len(local)
    if use_local:
        raw, source, reference = local, "LOCAL_POSITION_NED", "EKF origin"
        if home_local is not None:
            hn, he, hd = home_local
            raw = [(t, n - hn, e - he, up + hd) for t, n, e, up in local]
            reference = "HOME_POSITION"
    elif fixes:
        lat0, lon0 = home if home is not None else (fixes[0][1], fixes[0][2])
        reference = "HOME_POSITION" if home is not None else "first fix"
        east_scale = LATLON_TO_M * math.cos(math.radians(lat0 * 1e-7))
        raw = []
        for t, lat, lon, rel in fixes:
            n = (lat - lat0) * LATLON_TO_M
            # longitude difference wrapped across the antimeridian
            dlon = (lon - lon0 + 1_800_000_000) % 3_600_000_000 - 1_800_000_000
            e = dlon * east_scale
            if max(abs(n), abs(e)) > MAX_COORD_M:
                rejected += 1
                continue
            raw.append((t, n, e, rel))
        source = "GLOBAL_POSITION_INT"
    else:
        return FlightTrack((), "", math.nan, "", rejected)
    ordered: list[Sample] = []
    last_t = -math.inf
    for t, n, e, alt in raw:
        if t < last_t:  # a record out of time order: a clock jump, not flight
            rejected += 1
            continue
        last_t = t
        ordered.append((t, n, e, alt))
    if not ordered:
        return FlightTrack((), "", math.nan, "", rejected)
    t0 = ordered[0][0]
    track = tuple((t - t0, n, e, alt) for t, n, e, alt in ordered)
    return FlightTrack(track, source, t0, reference, rejected)
