"""What flyer read off a pair of SiK radios, as plain data (no I/O): each radio's banner
and parameter table, the remote's absence, and why nothing was read when it was not."""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

from flyer import sik_params as sp

if TYPE_CHECKING:
    from flyer.latency.radio import RadioParams


@dataclass(frozen=True, slots=True)
class RadioReading:
    banner: str
    params: dict[str, int]


@dataclass(frozen=True, slots=True)
class PairReading:
    port: str
    baud: int
    local: RadioReading
    remote: RadioReading | None  # None: out of reach

    def linked_model(self) -> RadioParams | None:
        """The TDM model of the two radios' settings when they agree (else None)."""
        from flyer.latency.radio import RadioParams

        if self.remote is None or sp.link_mismatches(self.local.params, self.remote.params):
            return None
        try:
            return RadioParams.from_sik(self.local.params, self.remote.params)
        except (ValueError, KeyError):
            return None


@dataclass(frozen=True, slots=True)
class RadiosSeen:
    """What `flyer run` and `flyer preflight` read before the link opens."""

    port: str
    reading: PairReading | None = None
    problem: str | None = None  # why it was not read (armed, no radio, ...), or None
    link_baud: int = 0  # the baud vehicle.link opens the port at (0: not said)

    def baud_problem(self, profile: Mapping[str, int]) -> str | None:
        """The line that says the link will be deaf: the ground radio answered at another
        baud than vehicle.link opens its port at (None: the same, or not known). At two
        rates a UART reads noise both ways, so nothing flyer sends or hears gets through."""
        r = self.reading
        if r is None or not self.link_baud or r.baud == self.link_baud:
            return None
        return (f"the ground radio on {self.port} answered at {r.baud} baud, not vehicle.link's "
                f"{self.link_baud}: flyer would hear nothing through it (noise both ways); "
                f"set vehicle.link's baud to {r.baud}, {self._radio_fix(profile)}")

    def _radio_fix(self, profile: Mapping[str, int]) -> str:
        """The other fix: the radio to the link's rate, as far as `apply` can do it."""
        codes = {baud: code for code, baud in sp.SERIAL_SPEEDS.items()}
        code = codes.get(self.link_baud)
        if code is None:
            return f"which is the only fix ({self.link_baud} is no rate a SiK radio runs)"
        if profile.get("SERIAL_SPEED") == code:
            return f"or run `flyer radio apply` to put the ground radio at {self.link_baud}"
        # apply changes the ground radio's rate only when the profile names it
        return (f"or add SERIAL_SPEED: {code} to vehicle.radio_profile and run "
                f"`flyer radio apply` to put the ground radio at {self.link_baud}")

    def differs(self, profile: Mapping[str, int]) -> dict[str, dict[str, int]]:
        """Per radio, the profile's values it does not hold ({} for each that does)."""
        r = self.reading
        if r is None:
            return {}
        out = {"local": {n: int(v) for n, v in profile.items() if r.local.params.get(n) != v}}
        if r.remote is not None:
            out["remote"] = {n: int(v) for n, v in profile.items()
                             if n != "SERIAL_SPEED" and r.remote.params.get(n) != v}
        return out

    def as_dict(self) -> dict[str, Any]:
        r = self.reading
        return {
            "port": self.port, "problem": self.problem,
            "baud": r.baud if r else None, "link_baud": self.link_baud or None,
            "local": dict(r.local.params) if r else None,
            "remote": dict(r.remote.params) if r and r.remote else None,
            "firmware": r.local.banner if r else None,
        }  # fmt: skip
