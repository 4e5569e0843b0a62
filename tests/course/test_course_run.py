"""The pilot model and the in-process course flight, through flyer's own mapping."""

import copy
import math
from pathlib import Path

import pytest
import yaml
from hypothesis import given, settings
from hypothesis import strategies as st

from flyer.config import ControllerConfig, config_from_data
from flyer.course.course import Course, Waypoint, generate_course
from flyer.course.pilot_model import Cue, HumanPilot, PilotParams, perceive
from flyer.course.run import RunOptions, fly_course
from flyer.course.scoring import Outcome
from flyer.mapping.hands import hand_deflection_deg

ROOT = Path(__file__).resolve().parents[2]
SIM = yaml.safe_load((ROOT / "configs" / "sim.yaml").read_text())
CFG = config_from_data(SIM)
SHORT = generate_course(3, count=12)
QUIET = PilotParams(hand_noise_deg=0.0)  # a pilot without tremor, for exact checks


def config(params=None, **safety):
    data = copy.deepcopy(SIM)
    data["safety"].update(safety)
    data["vehicle"]["params"].update(params or {})
    return config_from_data(data)


def hands_roll_pitch(sample):
    roll, pitch, _ = hand_deflection_deg(sample, 0.0)
    return roll, pitch


# ---------------------------------------------------------------- the pilot model


def test_the_pilot_reacts_to_the_arrow_after_its_reaction_delay():
    ctl = ControllerConfig(mode="attitude")
    pilot = HumanPilot(QUIET, ctl, seed=1)
    cue = Cue(0.0, math.radians(30), 0.0, 0.0, 0.0)  # waypoint 30 deg right, level
    early = pilot.update(cue, 0.0, 1 / 30)
    for i in range(1, 5):  # up to 0.13 s: the person has not seen it yet
        early = pilot.update(Cue(i / 30, math.radians(30), 0.0, 0.0, 0.0), i / 30, 1 / 30)
        assert hands_roll_pitch(early) == (0.0, 0.0)
    for i in range(5, 60):
        late = pilot.update(Cue(i / 30, math.radians(30), 0.0, 0.0, 0.0), i / 30, 1 / 30)
    roll, pitch = hands_roll_pitch(late)
    # Turn right: left hand up, right hand down, towards the coordinated bank it wants.
    assert late.left_deg > 0 > late.right_deg
    assert roll == pytest.approx(math.degrees(pilot.wanted_roll_rad) + ctl.deadband_deg, abs=0.1)
    assert pitch == pytest.approx(0.0, abs=1e-9)
    assert 0 < pilot.wanted_roll_rad <= math.radians(QUIET.max_bank_deg)


def test_a_waypoint_above_pitches_up_and_below_pitches_down():
    for elevation_deg, sign in ((8.0, 1), (-8.0, -1)):
        pilot = HumanPilot(QUIET, ControllerConfig(mode="attitude"), seed=1)
        for i in range(40):
            sample = pilot.update(Cue(i / 30, 0.0, math.radians(elevation_deg), 0.0, 0.0),
                                  i / 30, 1 / 30)
        _, pitch = hands_roll_pitch(sample)
        assert sign * pitch > 5.0


def test_with_flaps_the_hands_move_until_the_felt_attitude_is_the_wanted_one():
    ctl = ControllerConfig(mode="angular_velocity")
    params = PilotParams(hand_noise_deg=0.0, lead_s=0.0)
    pilot = HumanPilot(params, ctl, seed=1)
    wanted = None
    for i in range(30):  # felt level, wants a right bank: flaps right
        s = pilot.update(Cue(i / 30, math.radians(20), 0.0, 0.0, 0.0), i / 30, 1 / 30)
        wanted = pilot.wanted_roll_rad
    assert hands_roll_pitch(s)[0] > 2.0
    pilot = HumanPilot(params, ctl, seed=1)
    for i in range(60):  # already feels the bank it wants: hands back to (near) level
        s = pilot.update(Cue(i / 30, math.radians(20), 0.0, wanted, 0.0), i / 30, 1 / 30)
    assert abs(hands_roll_pitch(s)[0]) <= ctl.deadband_deg + 1e-6


@settings(max_examples=300, deadline=None)
@given(
    bearing=st.floats(-math.pi, math.pi), elevation=st.floats(-1.5, 1.5),
    felt_roll=st.floats(-1, 1), felt_pitch=st.floats(-1, 1),
    mode=st.sampled_from(["attitude", "angular_velocity"]), seed=st.integers(0, 50),
)
def test_the_hands_never_pass_their_travel(bearing, elevation, felt_roll, felt_pitch, mode,
                                           seed):
    params = PilotParams.drawn(seed)
    pilot = HumanPilot(params, ControllerConfig(mode=mode), seed)
    for i in range(20):
        s = pilot.update(Cue(i / 30, bearing, elevation, felt_roll, felt_pitch), i / 30, 1 / 30)
        assert abs(s.left_deg) <= params.max_hand_deg
        assert abs(s.right_deg) <= params.max_hand_deg


def test_the_arrow_is_relative_to_where_the_view_looks_and_to_the_horizon():
    # Flying east; the waypoint is north-east and 10 m up, 100 m away horizontally.
    cue = perceive(0.0, 0.0, 0.0, 50.0, 0.0, 12.0, 0.3,
                   100 * math.cos(math.radians(60)), 100 * math.sin(math.radians(60)), 60.0,
                   0.1, 0.0)
    assert math.degrees(cue.bearing_rad) == pytest.approx(-30.0)  # left of the view
    assert math.degrees(cue.elevation_rad) == pytest.approx(math.degrees(math.atan(0.1)))
    assert cue.felt_roll_rad == 0.1


def test_pilots_are_seeded_people():
    assert PilotParams.drawn(3) == PilotParams.drawn(3)
    assert PilotParams.drawn(3) != PilotParams.drawn(4)
    delays = [PilotParams.drawn(s).reaction_delay_s for s in range(30)]
    assert 0.17 < sum(delays) / len(delays) < 0.23
    assert all(p.max_hand_deg == 45.0 for p in map(PilotParams.drawn, range(5)))


# ---------------------------------------------------------------- flying the course


@pytest.mark.parametrize("mode", ["attitude", "angular_velocity"])
def test_a_short_course_in_both_mappings_scores_and_is_reproducible(mode):
    first = fly_course(SHORT, CFG, mode=mode, pilot_seed=4)
    again = fly_course(SHORT, CFG, mode=mode, pilot_seed=4)
    other = fly_course(SHORT, CFG, mode=mode, pilot_seed=5)
    assert first.score == again.score
    assert first.track == again.track
    assert first.score.scores_pct != other.score.scores_pct
    assert first.score.count(Outcome.PASSED) == 12
    # the simulated vehicle as strict as ArduCopter (climb 2.5 m/s, WPNAV_SPEED_UP): the
    # pilot model scored 73-98 % on it (the paper's people: 63-97 %, Table II)
    assert first.score.mean_pct > 65.0
    assert first.crashes == first.lost == 0
    # about the course's length at 12 m/s, not a hover and not an endless loop
    assert SHORT.length_m() / 12.0 < first.flight_time_s < 3 * SHORT.length_m() / 12.0
    # at most the Appendix A speed of 12 m/s; on the strict vehicle every bank change
    # costs speed (its velocity shaping lags the rotating command): 8-9 m/s here
    t, n, e, a = zip(*first.track, strict=True)
    path_m = sum(math.dist(p, q) for p, q in zip(zip(n, e, a, strict=True),
                                                  zip(n[1:], e[1:], a[1:], strict=True),
                                                  strict=False))
    assert 6.0 < path_m / (t[-1] - t[0]) < 12.5


def test_the_mapping_is_what_is_flown():
    att = fly_course(SHORT, CFG, mode="attitude", pilot_seed=4)
    acro = fly_course(SHORT, CFG, mode="angular_velocity", pilot_seed=4)
    assert att.params == acro.params  # one person, two mappings
    assert att.track != acro.track


def test_the_whole_paper_course_in_attitude_mode():
    run = fly_course(generate_course(1), CFG, mode="attitude", pilot_seed=0)
    assert run.score.count(Outcome.PASSED) == 84
    assert run.score.mean_pct > 85.0
    # 84 legs of about 40 m: 276 s at 12 m/s; the strict vehicle loses speed in each bank
    # change (397 s here)
    assert 250.0 < run.flight_time_s < 480.0


def test_hitting_the_ground_repositions_in_front_of_the_next_waypoint():
    # Waypoint 0 is under the ground: the pilot dives at it and hits the ground first
    # (a vehicle allowed to descend at 5 m/s: ArduCopter's stock WPNAV_SPEED_DN is 1.5).
    course = Course((Waypoint(60.0, 0.0, -10.0), Waypoint(160.0, 0.0, 30.0),
                     Waypoint(200.0, 0.0, 30.0)), Waypoint(0.0, 0.0, 8.0))
    seen = []
    cfg = config({"WPNAV_SPEED_DN": 500.0}, floor_m=0.0, max_descent_mps=6.0)
    run = fly_course(course, cfg, mode="attitude", pilot_seed=1, on_waypoint=seen.append)
    assert [r.outcome for r in run.score.results] == [Outcome.CRASHED, Outcome.PASSED,
                                                      Outcome.PASSED]
    assert run.crashes == 1
    assert [r.index for r in seen] == [0, 1, 2]
    assert min(p[3] for p in run.track) < 1.0
    # repositioned: a jump in the track to 30 m before waypoint 1
    jumps = [(p, q) for p, q in zip(run.track, run.track[1:], strict=False)
             if math.dist(p[1:], q[1:]) > 20.0]
    assert len(jumps) == 1
    assert jumps[0][1][1] == pytest.approx(160.0 - 30.0 * 140 / math.hypot(140, 40), abs=2.0)


def test_the_floor_keeps_the_vehicle_up_even_for_low_waypoints():
    course = Course(tuple(Waypoint(40.0 * i, 0.0, 5.0) for i in range(1, 6)),
                    Waypoint(0.0, 0.0, 25.0))
    run = fly_course(course, CFG, mode="attitude", pilot_seed=1)
    assert min(p[3] for p in run.track) > CFG.safety.floor_m - 4.0
    assert run.below_floor_s > 1.0  # the pilot kept trying: the floor pushed back
    assert run.crashes == 0
    assert all(r.distance_m > 10.0 for r in run.score.results)  # passed above the clouds


def test_a_waypoint_out_of_reach_is_lost_and_the_next_is_flown():
    course = Course((Waypoint(40.0, 0.0, 40.0), Waypoint(40.0, 250.0, 40.0),
                     Waypoint(80.0, 250.0, 40.0), Waypoint(120.0, 250.0, 40.0)),
                    Waypoint(0.0, 0.0, 40.0))
    run = fly_course(course, CFG, mode="attitude", pilot_seed=1)
    assert [r.outcome for r in run.score.results] == [Outcome.PASSED, Outcome.LOST,
                                                      Outcome.PASSED, Outcome.PASSED]
    assert run.lost == 1
    assert run.score.results[2].score_pct > 90.0


def test_too_long_on_one_waypoint_is_lost():
    run = fly_course(SHORT, CFG, mode="attitude", pilot_seed=1,
                     options=RunOptions(waypoint_timeout_s=1.0))
    assert run.score.count(Outcome.LOST) == 12  # 40 m at 12 m/s takes more than 1 s
    assert run.score.mean_pct == 0.0


def test_an_unknown_mode_is_refused():
    with pytest.raises(ValueError, match="mode must be"):
        fly_course(SHORT, CFG, mode="acro")
