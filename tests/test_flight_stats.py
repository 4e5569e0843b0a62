"""The flight summary's own figures (flyer/flight.py): what was heard, and only that."""

import math

from flyer.flight import FlightStats
from flyer.messages import VehicleState

NAN = math.nan


def _state(t_s: float, north_m: float = NAN) -> VehicleState:
    return VehicleState(t_s, t_s, 4, "GUIDED", True, False, 0.0, 0.0, 0.0, 0.0,
                        north_m, 0.0 if north_m == north_m else NAN,
                        -20.0 if north_m == north_m else NAN, 0.0, 0.0, 0.0, 20.0, 0.0)


def test_no_position_heard_is_an_unknown_distance_not_zero():
    """A flight whose vehicle sent no position (a link that heard nothing, or a heartbeat
    only) said distance_flown_m 0.0. It is unknown: null. Once positions come, their
    steps are the distance, 0 for one sample."""
    stats = FlightStats()
    assert stats.as_dict()["distance_flown_m"] is None
    for t in range(3):
        stats.update(_state(float(t)), flying=True)  # heartbeats only: no position
    assert stats.as_dict()["distance_flown_m"] is None
    stats.update(_state(3.0, north_m=0.0), flying=True)
    assert stats.as_dict()["distance_flown_m"] == 0.0
    stats.update(_state(4.0, north_m=12.5), flying=True)
    assert stats.as_dict()["distance_flown_m"] == 12.5
