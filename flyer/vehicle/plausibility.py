"""Plausibility gates: what the vehicle says is checked before anything believes it.

Pure code. The session passes every telemetry field through `TelemetryGate` before it
enters the vehicle state, the statistics, the floor or the fence. A rejected message is
counted by type and reason and does not refresh the telemetry's age, so a vehicle that
only sends nonsense ends in the telemetry-lost and then the blind failsafe (safety.md).

Bounds: a physical drone does not fly faster than `MAX_SPEED_MPS`, farther from home than
the configured reach, or jump further between two samples than its speed allows.
"""

from __future__ import annotations

import math
from collections import Counter
from dataclasses import dataclass, field

MAX_SPEED_MPS = 100.0  # no multicopter flies this fast: a speed beyond it is nonsense
MAX_RATE_RPS = 35.0  # 2,000 deg/s: a gyro's full scale
JUMP_SLACK_M = 10.0  # a GPS step or an EKF correction between two samples


def _finite(*values: float) -> bool:
    return all(math.isfinite(v) for v in values)


@dataclass(slots=True)
class TelemetryGate:
    """Checks telemetry fields; counts rejections per (message, reason)."""

    max_range_m: float = 10_000.0  # from home, horizontally and vertically
    rejected: Counter[tuple[str, str]] = field(default_factory=Counter)
    # the last accepted position and altitude, for the jump check
    _north_m: float = math.nan
    _east_m: float = math.nan
    _pos_t_s: float = -math.inf
    _alt_m: float = math.nan
    _alt_t_s: float = -math.inf

    def reject(self, kind: str, reason: str) -> str:
        self.rejected[(kind, reason)] += 1
        return reason

    def attitude(
        self, roll_rad: float, pitch_rad: float, yaw_rad: float, yaw_rate_rps: float
    ) -> str | None:
        """None if plausible, else the reason."""
        if not _finite(roll_rad, pitch_rad, yaw_rad, yaw_rate_rps):
            return self.reject("ATTITUDE", "non_finite")
        pi = math.pi + 1e-3  # float32 rounding of +-pi
        if abs(roll_rad) > pi or abs(pitch_rad) > math.pi / 2 + 1e-3 or abs(yaw_rad) > pi:
            return self.reject("ATTITUDE", "out_of_range")
        if abs(yaw_rate_rps) > MAX_RATE_RPS:
            return self.reject("ATTITUDE", "out_of_range")
        return None

    def velocity(self, kind: str, vn_mps: float, ve_mps: float, vd_mps: float) -> str | None:
        if not _finite(vn_mps, ve_mps, vd_mps):
            return self.reject(kind, "non_finite")
        if math.hypot(vn_mps, ve_mps, vd_mps) > MAX_SPEED_MPS:
            return self.reject(kind, "too_fast")
        return None

    def speed(self, kind: str, speed_mps: float) -> str | None:
        if not math.isfinite(speed_mps):
            return self.reject(kind, "non_finite")
        if abs(speed_mps) > MAX_SPEED_MPS:
            return self.reject(kind, "too_fast")
        return None

    def altitude(self, kind: str, alt_m: float, t_s: float) -> str | None:
        """Altitude above home (m)."""
        if not math.isfinite(alt_m):
            return self.reject(kind, "non_finite")
        if abs(alt_m) > self.max_range_m:
            return self.reject(kind, "out_of_reach")
        if math.isfinite(self._alt_m):
            allowed = MAX_SPEED_MPS * max(0.0, t_s - self._alt_t_s) + JUMP_SLACK_M
            if abs(alt_m - self._alt_m) > allowed:
                return self.reject(kind, "jump")
        self._alt_m, self._alt_t_s = alt_m, t_s
        return None

    def position(self, kind: str, north_m: float, east_m: float, t_s: float) -> str | None:
        """Horizontal position relative to home (m)."""
        if not _finite(north_m, east_m):
            return self.reject(kind, "non_finite")
        if math.hypot(north_m, east_m) > self.max_range_m:
            return self.reject(kind, "out_of_reach")
        if math.isfinite(self._north_m):
            allowed = MAX_SPEED_MPS * max(0.0, t_s - self._pos_t_s) + JUMP_SLACK_M
            if math.hypot(north_m - self._north_m, east_m - self._east_m) > allowed:
                return self.reject(kind, "jump")
        self._north_m, self._east_m, self._pos_t_s = north_m, east_m, t_s
        return None

    def rehome(self) -> None:
        """Home moved: the last accepted position is in the old frame."""
        self._north_m = self._east_m = math.nan

    def summary(self) -> dict[str, dict[str, int]]:
        out: dict[str, dict[str, int]] = {}
        for (kind, reason), n in sorted(self.rejected.items()):
            out.setdefault(kind, {})[reason] = n
        return out

    @property
    def total(self) -> int:
        return sum(self.rejected.values())
