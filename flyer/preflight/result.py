"""A check's outcome and the verdict over all of them."""

from __future__ import annotations

from collections.abc import Iterable
from dataclasses import dataclass, field
from typing import Any

PASS, WARN, FAIL = "PASS", "WARN", "FAIL"
_RANK = {PASS: 0, WARN: 1, FAIL: 2}
ORDER = ("link", "signing", "commands answered", "vehicle health", "parameters",
         "safety pilot", "devices", "envelope")  # fmt: skip


@dataclass(frozen=True, slots=True)
class Check:
    """One line of the checklist: `name`, PASS / WARN / FAIL, why; `details` go to --json."""

    name: str
    status: str
    reason: str
    notes: tuple[str, ...] = ()  # one more line each, under the check's line
    details: dict[str, Any] = field(default_factory=dict)

    def as_dict(self) -> dict[str, Any]:
        return {"name": self.name, "status": self.status, "reason": self.reason,
                "notes": list(self.notes), "details": self.details}  # fmt: skip


def worst(statuses: Iterable[str]) -> str:
    return max(statuses, key=lambda s: _RANK[s], default=PASS)


def exit_status(checks: Iterable[Check]) -> int:
    """0 all pass, 1 warnings, 2 a failure."""
    return _RANK[worst(c.status for c in checks)]


def verdict_line(checks: list[Check]) -> str:
    n = {s: sum(c.status == s for c in checks) for s in (PASS, WARN, FAIL)}
    counts = f"{n[PASS]} pass, {n[WARN]} warn, {n[FAIL]} fail"
    status = worst(c.status for c in checks)
    if status == FAIL:
        names = ", ".join(c.name for c in checks if c.status == FAIL)
        return f"NOT READY ({counts}): fix {names} before the safety pilot takes off"
    if status == WARN:
        return f"READY WITH WARNINGS ({counts}): read each WARN before take-off"
    return f"READY ({counts})"


__all__ = ["FAIL", "ORDER", "PASS", "WARN", "Check", "exit_status", "verdict_line", "worst"]
