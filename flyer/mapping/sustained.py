"""The speed the vehicle holds: what it sustains on straight, level legs against what it
is sent.

Appendix A's turn is coordinated only at the speed the vehicle really flies: its yaw rate
g tan(phi) / v turns a velocity of length v_flown with a lateral acceleration of
v_flown / v * g tan(phi). A vehicle held under the commanded speed by drag or wind (PX4's
SIH quad, 1 kg with a linear drag of 1 N per m/s, tops out near 9.8 m/s at 45 deg of
tilt) flies a wider, uncoordinated turn, and the platform, which shows the turn the
vehicle flies, rolls less than the hands. So the turn takes the yaw rate from the speed
the vehicle holds (flyer.mapping.fixed_wing's `turn_speed_mps`).

The estimate is slow and robust on purpose: a fast one (the speed of this instant) would
feed back, since a turn slows the vehicle, a slower vehicle turns faster for the same
bank, and the faster turn slows it more. It is the median of the last WINDOW samples of
horizontal speed taken on straight, level legs (yaw rate and climb rate low, the command
at the same speed for SETTLE_S), SAMPLE_PERIOD_S apart on the vehicle's own clock: a
window of a fixed length, so no memory grows.

In wind the speed over the ground depends on the heading: upwind the airframe's top
airspeed less the wind, downwind the command. Given the wind (flyer.mapping.wind), the
straight samples that fell short of the command say the top airspeed (the median of
|v - w| over them), and `turn_speed_at` gives the speed it can hold along a course:
u.w + sqrt(va^2 - (u x w)^2). Without a wind, or with no sample short of the command, it
is the one median. These samples come from straight legs too: the turn's own speed never
feeds back into its yaw rate.

Pure: no clock, no I/O. `update` returns the lines to log (settled, changed, cannot
reach the commanded speed); the caller logs them.
"""

from __future__ import annotations

import math
import statistics
from collections import deque
from dataclasses import dataclass

from flyer.messages import VehicleState, VelocityCommand

STRAIGHT_YAW_RATE_RPS = 0.15  # at the lean limit a turn this slow costs under 1 % of the speed
LEVEL_CLIMB_MPS = 0.5
SETTLE_S = 1.0  # straight and level this long before its speed counts (the speed regained)
SAMPLE_PERIOD_S = 0.2  # vehicle time between samples
WINDOW = 150  # samples: the last 30 s of straight flight
MIN_SAMPLES = 10  # 2 s of straight flight before the first estimate
CHANGE_SHARE = 0.05  # a change of more than 5 % is said again
SHORT_SHARE = 0.97  # under 97 % of the commanded speed: it cannot reach it
_COMMAND_STEADY_SHARE = 0.02  # the commanded speed moved by less than this share
MIN_TURN_SPEED_MPS = 2.0  # slower along a course (a headwind above the top airspeed): this
_MIN_COURSE_SPEED_MPS = 2.0  # below this the course is noise: the one median


@dataclass(frozen=True, slots=True)
class SustainedEstimate:
    """The estimate as it is now: None until MIN_SAMPLES straight samples."""

    speed_mps: float | None
    commanded_mps: float  # the median commanded horizontal speed of the same samples
    samples: int


class SustainedSpeed:
    """Fed each tick with the vehicle's newest state and the last command sent."""

    def __init__(self, *, window: int = WINDOW, min_samples: int = MIN_SAMPLES) -> None:
        self._speeds: deque[float] = deque(maxlen=window)
        self._commanded: deque[float] = deque(maxlen=window)
        # ground velocity (n, e) of the straight samples short of the command: the top
        # airspeed, once the wind is known
        self._short: deque[tuple[float, float]] = deque(maxlen=window)
        self._air_cache: tuple[float, float, float] | None = None  # wind n, e, top airspeed
        self._min_samples = max(1, min(min_samples, window))
        self._last_state_t_s = -math.inf
        self._last_sample_t_s = -math.inf
        self._straight_since_s: float | None = None
        self._leg_command_mps = math.nan
        self._said_mps: float | None = None  # the value last logged
        self._said_short = False
        self.speed_mps: float | None = None  # the estimate (m/s), None until settled

    @property
    def estimate(self) -> SustainedEstimate:
        commanded = statistics.median(self._commanded) if self._commanded else math.nan
        return SustainedEstimate(self.speed_mps, commanded, len(self._speeds))

    def turn_speed_mps(self, commanded_mps: float) -> float | None:
        """The speed for the turn's yaw rate: the estimate, never above the command."""
        if self.speed_mps is None or not (commanded_mps > 0.0):
            return None
        return min(commanded_mps, self.speed_mps)

    def turn_speed_at(
        self, vn_mps: float, ve_mps: float, wind_n_mps: float | None, wind_e_mps: float | None
    ) -> float | None:
        """The speed for the turn's yaw rate along the course of (vn, ve): the one median,
        or, with the wind known and samples short of the command, the speed the top
        airspeed gives along that course. None until settled (the caller caps it at the
        command)."""
        v = self.speed_mps
        if v is None or wind_n_mps is None or wind_e_mps is None:
            return v
        if len(self._short) < self._min_samples:
            return v  # it reaches the command on its straight legs
        speed = math.hypot(vn_mps, ve_mps)
        if not (math.isfinite(speed) and speed > _MIN_COURSE_SPEED_MPS):
            return v
        va = self._top_airspeed(wind_n_mps, wind_e_mps)
        un, ue = vn_mps / speed, ve_mps / speed
        along = un * wind_n_mps + ue * wind_e_mps
        cross = un * wind_e_mps - ue * wind_n_mps
        ground = along + math.sqrt(max(va * va - cross * cross, 0.0))
        return max(ground, MIN_TURN_SPEED_MPS)

    def _top_airspeed(self, wn: float, we: float) -> float:
        c = self._air_cache
        if c is None or math.hypot(c[0] - wn, c[1] - we) > 0.2:
            va = statistics.median(math.hypot(n - wn, e - we) for n, e in self._short)
            self._air_cache = c = (wn, we, va)
        return c[2]

    def update(
        self, state: VehicleState, command: VelocityCommand | None, steering: bool
    ) -> list[str]:
        """Fold in `state` if it is new; the lines to log (usually none)."""
        if state.t_s == self._last_state_t_s:
            return []
        self._last_state_t_s = t_s = state.t_s
        speed = math.hypot(state.vn_mps, state.ve_mps)
        commanded = math.hypot(command.vx_mps, command.vy_mps) if command is not None else 0.0
        straight = (
            steering
            and commanded > 0.5
            and math.isfinite(speed)
            and abs(state.yaw_rate_rps) < STRAIGHT_YAW_RATE_RPS
            and abs(state.vd_mps) < LEVEL_CLIMB_MPS
            and command is not None
            and abs(command.yaw_rate_rps) < STRAIGHT_YAW_RATE_RPS
            and abs(command.vz_up_mps) < LEVEL_CLIMB_MPS
        )
        if straight and self._straight_since_s is not None and not (
            abs(commanded - self._leg_command_mps) <= _COMMAND_STEADY_SHARE * commanded
        ):
            straight = False  # the command's speed changed: a new leg
        if not straight:
            self._straight_since_s = None
            return []
        if self._straight_since_s is None:
            self._straight_since_s, self._leg_command_mps = t_s, commanded
            return []
        if t_s - self._straight_since_s < SETTLE_S or t_s - self._last_sample_t_s < SAMPLE_PERIOD_S:
            return []
        self._last_sample_t_s = t_s
        self._speeds.append(speed)
        self._commanded.append(commanded)
        if speed < SHORT_SHARE * commanded:
            self._short.append((state.vn_mps, state.ve_mps))
            self._air_cache = None
        if len(self._speeds) < self._min_samples:
            return []
        self.speed_mps = statistics.median(self._speeds)
        return self._news()

    def _news(self) -> list[str]:
        v = self.speed_mps
        assert v is not None
        lines = []
        said = self._said_mps
        commanded = statistics.median(self._commanded)
        if said is None or abs(v - said) > CHANGE_SHARE * said:
            what = "settled" if said is None else f"changed from {said:.1f}"
            lines.append(f"sustained speed {what}: the vehicle holds {v:.1f} m/s on straight "
                         f"legs, sent {commanded:.1f}; the turn's yaw rate is taken at "
                         f"{min(v, commanded):.1f} m/s")  # fmt: skip
            self._said_mps = v
        short = v < SHORT_SHARE * commanded
        if short and not self._said_short:
            lines.append(f"the vehicle cannot reach controller.speed_mps: it holds {v:.1f} "
                         f"m/s of the {commanded:.1f} sent (drag, wind or its lean limit)")
        elif not short and self._said_short:
            lines.append(f"the vehicle reaches the commanded speed again: {v:.1f} m/s")
        self._said_short = short
        return lines


__all__ = ["SustainedEstimate", "SustainedSpeed"]
