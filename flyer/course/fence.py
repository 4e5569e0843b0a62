"""Whether a course lies where the daemon lets the vehicle go.

The daemon's envelope (flyer/safety/envelope.py) pushes the vehicle inward over the
fence's last `geofence_margin_m` and hovers it beyond `geofence_radius_m`, pushes it
down over the ceiling's last CEILING_MARGIN_M, and up under `floor_m`. A cloud past
those bounds is one the person cannot reach however well they fly: a live session on
such a course scores the fence, not the person. Pure: a course and a config in, lines out.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from flyer.config import CEILING_MARGIN_M, SafetyConfig
from flyer.course.course import Course


@dataclass(frozen=True, slots=True)
class FenceFit:
    """The course's waypoints that lie outside the reachable space, and its bounds."""

    outside: tuple[str, ...]  # one entry per waypoint outside, "#12 at 212 m from home"
    max_radius_m: float  # where the fence's inward push starts
    max_alt_m: float  # where the ceiling's downward push starts
    min_alt_m: float  # the floor

    @property
    def fits(self) -> bool:
        return not self.outside

    def line(self, count: int, generated: bool = False) -> str:
        """One line: how many, the first few, the bounds, and how to get a course that
        fits (`generated`: a course flyer makes itself, the protocol's, has no flags)."""
        shown = ", ".join(self.outside[:3]) + (", ..." if len(self.outside) > 3 else "")
        fix = ("the protocol's own courses need a larger field" if generated else
               f"`flyer course generate --radius {self.max_radius_m:g} --min-alt "
               f"{self.min_alt_m:g} --max-alt {self.max_alt_m:g}` makes a course that fits")
        return (f"{len(self.outside)} of {count} waypoints lie where the config's fence keeps "
                f"the vehicle from ({shown}): it flies within {self.max_radius_m:g} m of home "
                f"and {self.min_alt_m:g}..{self.max_alt_m:g} m up (safety.geofence_radius_m "
                f"less geofence_margin_m, the floor, the ceiling less {CEILING_MARGIN_M:g} m); "
                f"{fix}")


def fence_fit(course: Course, safety: SafetyConfig) -> FenceFit:
    max_r = safety.geofence_radius_m - safety.geofence_margin_m
    max_alt = safety.geofence_ceiling_m - CEILING_MARGIN_M
    min_alt = safety.floor_m
    outside = []
    for i, wp in enumerate(course.waypoints):
        r_m = math.hypot(wp.north_m, wp.east_m)
        if r_m > max_r:
            outside.append(f"#{i} at {r_m:.0f} m from home")
        elif wp.alt_m > max_alt:
            outside.append(f"#{i} at {wp.alt_m:.0f} m up")
        elif wp.alt_m < min_alt:
            outside.append(f"#{i} at {wp.alt_m:.0f} m up, under the floor")
    return FenceFit(tuple(outside), max_r, max_alt, min_alt)
