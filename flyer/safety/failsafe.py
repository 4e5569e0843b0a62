"""Failsafes: what the tick does when an input dies, as a pure state machine.

Each failsafe is an episode with a start and an end, kept for the summary
(`failsafes: [{kind, started_s, duration_s}]`) and logged once when it starts and
once when it ends, never per tick.

Kinds (docs/safety.md has the whole table with recovery):
  input_lost      no paddle sample for paddles.max_age_s     -> hands level (straight and level)
  input_hover     no paddle sample for safety.input_hover_s  -> hover (zero velocity)
  telemetry_lost  no telemetry for telemetry_timeout_s       -> platform neutral, fan off
  kill_switch     operator key or SIGUSR1                    -> hover until released
  geofence        beyond the fence                           -> hover
  blind           no fresh position or altitude for
                  safety.blind_hover_s while flyer commands  -> hover (the vehicle's own hold)
  left_guided     vehicle left GUIDED while flyer steered    -> stop steering
"""

from __future__ import annotations

import math
from collections import deque
from dataclasses import dataclass, field
from enum import StrEnum


class Action(StrEnum):
    FLY = "fly"  # the person's command
    LEVEL = "level"  # hands level: straight and level at v
    HOVER = "hover"  # zero velocity


@dataclass(slots=True)
class Episode:
    kind: str
    started_s: float
    ended_s: float = math.nan

    def as_dict(self, t0_s: float, now_s: float) -> dict[str, float | str]:
        end = self.ended_s if math.isfinite(self.ended_s) else now_s
        return {
            "kind": self.kind,
            "started_s": round(self.started_s - t0_s, 3),
            "duration_s": round(end - self.started_s, 3),
        }


MAX_EPISODES = 1000  # kept for the summary: the newest ones
_NOTHING: tuple[list[Episode], list[Episode]] = ([], [])  # read-only: never appended to


@dataclass(slots=True)
class FailsafeInputs:
    """What the tick knows, this tick."""

    now_s: float
    paddle_t_s: float  # arrival of the newest paddle sample (-inf: never)
    telemetry_t_s: float  # arrival of the newest vehicle telemetry (-inf: never)
    kill: bool
    fence_breach: bool
    steering: bool  # GUIDED and flying: the failsafes that act on commands apply
    left_guided: bool  # this tick: the vehicle left GUIDED while flyer steered
    # the newest accepted position and altitude (-inf: never): the floor and the fence
    # cannot act without them
    position_t_s: float = math.inf
    altitude_t_s: float = math.inf
    commanding: bool | None = None  # steering or climbing out; None: as `steering`


@dataclass(slots=True)
class Failsafes:
    """Evaluates every failsafe each tick; keeps the episodes."""

    input_max_age_s: float
    input_hover_s: float
    telemetry_timeout_s: float
    blind_hover_s: float = 3.0
    # the newest MAX_EPISODES (a failsafe flapping all day must not grow it), and how many
    episodes: deque[Episode] = field(default_factory=lambda: deque(maxlen=MAX_EPISODES))
    episodes_total: int = 0
    _open: dict[str, Episode] = field(default_factory=dict)
    started: list[Episode] = field(default_factory=list)  # since the last drain
    ended: list[Episode] = field(default_factory=list)

    def _set(self, kind: str, active: bool, now_s: float) -> None:
        if active is (kind in self._open):
            return  # no change: the usual tick
        ep = self._open.get(kind)
        if active and ep is None:
            ep = Episode(kind, now_s)
            self._open[kind] = ep
            self.episodes.append(ep)
            self.episodes_total += 1
            self.started.append(ep)
        elif not active and ep is not None:
            ep.ended_s = now_s
            del self._open[kind]
            self.ended.append(ep)

    def active(self, kind: str) -> bool:
        return kind in self._open

    def active_kinds(self) -> list[str]:
        return sorted(self._open)

    @property
    def telemetry_lost(self) -> bool:
        return "telemetry_lost" in self._open

    def update(self, x: FailsafeInputs) -> Action:
        now = x.now_s
        input_age = now - x.paddle_t_s
        telemetry_age = now - x.telemetry_t_s
        # Input failsafes count only while flyer steers: on the ground there is nothing
        # to save, and a field flight starts with the safety pilot in charge.
        self._set("input_hover", x.steering and input_age > self.input_hover_s, now)
        lost = x.steering and input_age > self.input_max_age_s and not self.active("input_hover")
        self._set("input_lost", lost, now)
        seen = math.isfinite(x.telemetry_t_s)
        self._set("telemetry_lost", seen and telemetry_age > self.telemetry_timeout_s, now)
        self._set("kill_switch", x.kill, now)
        commanding = x.steering if x.commanding is None else x.commanding
        self._set("geofence", commanding and x.fence_breach, now)
        blind_age = now - min(x.position_t_s, x.altitude_t_s)
        self._set("blind", commanding and not blind_age <= self.blind_hover_s, now)
        if x.left_guided:
            self._set("left_guided", True, now)
        elif x.steering:
            self._set("left_guided", False, now)
        if x.kill or self.active("input_hover") or self.active("geofence") or self.active("blind"):
            return Action.HOVER
        if self.active("input_lost"):
            return Action.LEVEL
        return Action.FLY

    def drain(self) -> tuple[list[Episode], list[Episode]]:
        """Episodes started and ended since the last call (for one log line each)."""
        if not self.started and not self.ended:
            return _NOTHING  # the usual tick: no allocation
        started, ended = self.started, self.ended
        self.started, self.ended = [], []
        return started, ended

    def summary(self, t0_s: float, now_s: float) -> list[dict[str, float | str]]:
        return [ep.as_dict(t0_s, now_s) for ep in self.episodes]
