"""The simulated vehicle's records: a bounded window of the newest, with a running total.

A vehicle simulated all day at a demo receives ~2.6 million setpoints a day at 30 Hz; it
keeps the newest `maxlen` of each record (a `collections.deque`) and counts every one, so
a summary's totals do not need the records themselves. Tests that read a whole flight's
history ask for a longer window (tests/conftest.py).
"""

from __future__ import annotations

from collections import deque
from collections.abc import Iterable
from typing import TypeVar

T = TypeVar("T")

# flyer run's embedded vehicle: 20 s of 30 Hz setpoints, 60 s of the 10 Hz track
HISTORY_RECORDS = 600


class History(deque[T]):
    """A deque of the newest `maxlen` records; `total` counts every record appended."""

    __slots__ = ("total",)

    def __init__(self, iterable: Iterable[T] = (), maxlen: int = HISTORY_RECORDS) -> None:
        if maxlen < 1:
            raise ValueError(f"a record window needs at least 1 record, got {maxlen}")
        super().__init__((), maxlen)
        self.total = 0
        self.extend(iterable)  # deque's copy() comes here too: (items, maxlen)

    def append(self, item: T) -> None:
        super().append(item)
        self.total += 1

    def extend(self, items: Iterable[T]) -> None:
        for item in items:
            self.append(item)

    @property
    def dropped(self) -> int:
        """Records appended and no longer held."""
        return self.total - len(self)
