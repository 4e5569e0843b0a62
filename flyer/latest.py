"""Latest-value holders: the tick takes the newest sample and its age, never a backlog."""

from __future__ import annotations

import math
from collections.abc import Callable
from typing import Generic, TypeVar

T = TypeVar("T")


class Latest(Generic[T]):
    """Holds the newest value of a source and when it arrived (monotonic seconds)."""

    __slots__ = ("count", "listener", "t_s", "value")

    def __init__(self) -> None:
        self.value: T | None = None
        self.t_s = -math.inf
        self.count = 0
        # told of each new value as it arrives (the daemon runs the step that uses it);
        # it must not raise: it runs in the source's own callback
        self.listener: Callable[[T, float], None] | None = None

    def put(self, value: T, t_s: float) -> None:
        self.value = value
        self.t_s = t_s
        self.count += 1
        if self.listener is not None:
            self.listener(value, t_s)

    def age_s(self, now_s: float) -> float:
        return now_s - self.t_s

    def fresh(self, now_s: float, max_age_s: float) -> T | None:
        """The value if it is younger than `max_age_s`, else None (the caller's safe value)."""
        if self.value is None or now_s - self.t_s > max_age_s:
            return None
        return self.value
