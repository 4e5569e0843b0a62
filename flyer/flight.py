"""Flight statistics for the summary: pure bookkeeping over vehicle states."""

from __future__ import annotations

import math
from dataclasses import dataclass, field

from flyer.latency.stats import Histogram
from flyer.mapping.sustained import SustainedSpeed
from flyer.mapping.wind import WindEstimator
from flyer.messages import VehicleState


@dataclass(slots=True)
class FlightStats:
    """Distance and altitude range over the flight after the takeoff; the horizontal
    speed over the steering phase."""

    distance_flown_m: float = 0.0
    min_altitude_m: float = math.inf
    max_altitude_m: float = -math.inf
    _last: tuple[float, float, float] | None = None
    _last_t_s: float = -math.inf
    # horizontal speed of each new state while steering, binned (0.01 m/s, to 100 m/s):
    # the percentiles of a whole flight in 80 KB, however long it flies
    _speeds_mps: Histogram = field(default_factory=lambda: Histogram(0.01, 100.0))
    # the speed the vehicle holds on straight legs (fed by the tick with the command sent)
    sustained: SustainedSpeed = field(default_factory=SustainedSpeed)
    wind: WindEstimator = field(default_factory=WindEstimator)  # the wind it fights

    def update(self, state: VehicleState, flying: bool) -> None:
        """Fold in `state` if it is new; altitudes count only while `flying`."""
        if state.t_s == self._last_t_s:
            return
        self._last_t_s = state.t_s
        self.wind.update(state, flying)
        if flying:
            speed = math.hypot(state.vn_mps, state.ve_mps)
            self._speeds_mps.add(speed)  # a NaN is counted and refused
        pos = (state.north_m, state.east_m, state.down_m)
        if not all(math.isfinite(v) for v in pos):
            return
        if self._last is not None:
            step = math.dist(pos, self._last)
            if step < 100.0:  # a jump this large is a reset of the vehicle's origin
                self.distance_flown_m += step
        self._last = pos
        alt = state.relative_alt_m
        if flying and math.isfinite(alt):
            self.min_altitude_m = min(self.min_altitude_m, alt)
            self.max_altitude_m = max(self.max_altitude_m, alt)

    def as_dict(self) -> dict[str, object]:
        def finite(x: float) -> float | None:
            return round(x, 3) if math.isfinite(x) else None

        return {
            # no position ever heard: unknown, not 0 m
            "distance_flown_m": round(self.distance_flown_m, 3) if self._last else None,
            "min_altitude_m": finite(self.min_altitude_m),
            "max_altitude_m": finite(self.max_altitude_m),
            "speed_mps": self.speed_summary(),
            "speed_sustained_mps": finite(self.sustained.speed_mps or math.nan),
            **self.wind.fields(),
        }

    def turn_speed_mps(self, state: VehicleState) -> float | None:
        """The speed the vehicle holds along its course now, for the turn's yaw rate."""
        w = self.wind.estimate
        return self.sustained.turn_speed_at(state.vn_mps, state.ve_mps,
                                            w.north_mps if w else None, w.east_mps if w else None)

    def status_fields(self) -> dict[str, object]:
        """For the status line: the speed the vehicle holds, the wind it fights."""
        v = self.sustained.speed_mps
        return {"sustained_mps": None if v is None else round(v, 1), **self.wind.fields()}

    def speed_summary(self) -> dict[str, float | int | None]:
        """speed_mps: horizontal speed while steering, {min, p10, median, samples}."""
        v = self._speeds_mps
        if not v.count:
            return {"min": None, "p10": None, "median": None, "samples": 0}
        return {"min": round(v.min, 3), "p10": round(v.percentile(10), 3),
                "median": round(v.percentile(50), 3), "samples": v.count}  # fmt: skip
