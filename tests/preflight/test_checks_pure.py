"""The pure checks (flyer/preflight/checks.py) on crafted observations: hostile parameter
values, the safety pilot's mode switch, the failsafe backstop, what "answered" means."""

import math
from pathlib import Path

import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from pymavlink.dialects.v20 import ardupilotmega as mav

from flyer.config import load_config
from flyer.preflight.checks import param_names, run_checks
from flyer.preflight.observation import Heartbeat, Observation
from flyer.preflight.result import FAIL, PASS, WARN
from flyer.vehicle.diagnosis import LinkFacts

ROOT = Path(__file__).resolve().parents[2]
CFG = load_config(ROOT / "configs" / "sim.yaml")
GUIDED, STABILIZE, LOITER = 4, 0, 5
RC = mav.MAV_SYS_STATUS_SENSOR_RC_RECEIVER
SENSORS = 0x3FFFFF

# what a vehicle set up right answers (the sim's values after the profile; the backstop set)
GOOD = {
    "FS_GCS_ENABLE": 1.0, "FS_THR_ENABLE": 1.0, "FS_THR_VALUE": 975.0, "GUID_TIMEOUT": 3.0,
    "FENCE_ENABLE": 1.0, "FENCE_ALT_MAX": 200.0, "FENCE_RADIUS": 500.0, "RTL_ALT": 4000.0,
    "FENCE_TYPE": 7.0, "FENCE_ACTION": 1.0, "FS_OPTIONS": 0.0, "FLTMODE_CH": 5.0,
    "FLTMODE1": STABILIZE, "FLTMODE2": LOITER, "FLTMODE3": GUIDED, "FLTMODE4": STABILIZE,
    "FLTMODE5": STABILIZE, "FLTMODE6": STABILIZE,
    "MAV_GCS_SYSID": 251.0, "MAV_GCS_SYSID_HI": 0.0,  # its GCS is flyer (vehicle.source_system)
}  # fmt: skip


def _params(cfg=CFG, **over):
    values = {n: GOOD.get(n, 1000.0) for n in param_names(cfg)}
    values.update(over)
    return values


def _obs(params=None, rc_pwm5=1165, chancount=16, sensors=(SENSORS, SENSORS, SENSORS),
         answers=None, commands_answered=3, timesync=5, own_id_packets=0):
    pwm = [1500] * 18
    pwm[4] = rc_pwm5
    facts = LinkFacts(we_sign=False, signed_in=0, good_signatures=0, bad_signatures=0,
                      rejected=0, vehicle_packets=100, vehicle_heartbeats=5, other_autopilots=(),
                      target_component_seen=True, commands_sent=3,
                      commands_answered=commands_answered, own_id_packets=own_id_packets,
                      own_id_component=190 if own_id_packets else None)
    return Observation(
        link_url="udpout:127.0.0.1:1", heartbeat=Heartbeat(1, 1, 3, 2, 0, "STABILIZE", False),
        facts=facts, params=_params() if params is None else params, rc=(chancount,
                                                                          tuple(pwm), 255),
        sensors=sensors, ekf_flags=0x3FF, gps=(3, 12), battery=(12.6, 100),
        prearm_ok=True, timesync_sent=5, timesync_answered=timesync,
        answers={"AUTOPILOT_VERSION request": "ACCEPTED"} if answers is None else answers)


def _by_name(obs, cfg=CFG):
    return {c.name: c for c in run_checks(cfg, obs)}


def test_the_crafted_good_vehicle_passes():
    checks = _by_name(_obs())
    for name in ("commands answered", "parameters", "safety pilot"):
        assert checks[name].status == PASS, checks[name]


# ------------------------------------------------------------------ item 2: NaN/inf
NAMES = [n for n in param_names(CFG) if n not in CFG.vehicle.params]
HOSTILE = st.one_of(st.floats(allow_nan=True, allow_infinity=True),
                    st.sampled_from([math.nan, math.inf, -math.inf, 1e308, -1e308, 19.0, 255.0,
                                     0.0, -1.0, 2.0**63]))  # fmt: skip


@pytest.mark.parametrize("value", [math.nan, math.inf, -math.inf])
@pytest.mark.parametrize("name", NAMES)
def test_a_non_finite_value_is_never_a_pass_and_never_raises(name, value):
    checks = _by_name(_obs(_params(**{name: value})))
    assert checks["parameters"].status != PASS
    assert name in checks["parameters"].reason
    if name.startswith("FLTMODE"):
        assert checks["safety pilot"].status != PASS


@settings(max_examples=300, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(st.dictionaries(st.sampled_from(NAMES), HOSTILE, min_size=1),
       st.integers(0, 255), st.integers(0, 65535))  # fmt: skip
def test_arbitrary_floats_in_every_parameter_read_never_raise(over, chancount, pwm5):
    checks = _by_name(_obs(_params(**over), rc_pwm5=pwm5, chancount=chancount))
    if any(not math.isfinite(v) for v in over.values()):
        assert checks["parameters"].status != PASS


def test_a_mode_channel_past_the_eighteen_pwm_fields_is_a_warn_not_an_index_error():
    checks = _by_name(_obs(_params(FLTMODE_CH=19.0), chancount=19))
    assert checks["safety pilot"].status == WARN
    assert "FLTMODE_CH 19" in checks["safety pilot"].reason


# --------------------------------------------------------------- item 4: safety pilot
def test_all_six_positions_guided_fails_even_with_auto_takeoff():
    assert CFG.vehicle.auto_takeoff.enabled  # configs/sim.yaml: flyer sets GUIDED itself
    every = {f"FLTMODE{n}": float(GUIDED) for n in range(1, 7)}
    c = _by_name(_obs(_params(**every)))["safety pilot"]
    assert c.status == FAIL and "cannot take the vehicle back" in c.reason


@pytest.mark.parametrize("pwm", [0, 900, 2200, 65535])
def test_a_pwm_outside_900_2200_is_no_switch_reading(pwm):
    c = _by_name(_obs(rc_pwm5=pwm))["safety pilot"]
    assert c.status == FAIL and "no valid switch reading" in c.reason


def test_pwm_901_and_2199_are_positions_1_and_6():
    assert "position 1" in _by_name(_obs(rc_pwm5=901))["safety pilot"].reason
    assert "position 6" in _by_name(_obs(rc_pwm5=2199))["safety pilot"].reason


def test_an_unhealthy_rc_receiver_in_sys_status_fails_despite_channels():
    c = _by_name(_obs(sensors=(SENSORS, SENSORS, SENSORS & ~RC)))["safety pilot"]
    assert c.status == FAIL and "RC_RECEIVER" in c.reason


def test_a_vehicle_that_does_not_report_the_receiver_is_judged_by_the_channels():
    c = _by_name(_obs(sensors=(SENSORS & ~RC, SENSORS & ~RC, SENSORS & ~RC)))["safety pilot"]
    assert c.status == PASS


# --------------------------------------------------------- item 5: the fence's teeth
@pytest.mark.parametrize(("over", "words"), [
    ({"FENCE_ACTION": 0.0}, "only reports a breach (FENCE_ACTION 0)"),
    ({"FENCE_TYPE": 4.0}, "no altitude fence"),
    ({"FENCE_TYPE": 5.0}, "no circle fence"),
    ({"FS_OPTIONS": 4.0}, "continue if in Guided on RC failsafe"),
    ({"FS_OPTIONS": 20.0}, "continue if in Guided on RC failsafe"),
])  # fmt: skip
def test_a_fence_or_failsafe_without_teeth_is_a_warn(over, words):
    c = _by_name(_obs(_params(**over)))["parameters"]
    assert c.status == WARN and words in c.reason, c.reason


def test_the_stock_fs_options_16_and_a_full_fence_pass():
    c = _by_name(_obs(_params(FS_OPTIONS=16.0, FENCE_TYPE=7.0, FENCE_ACTION=1.0)))["parameters"]
    assert c.status == PASS, c.reason


# ------------------------------------------------- item 7: what "answered" needs
def test_timesync_alone_is_a_warn_not_a_pass():
    obs = _obs(params={n: None for n in param_names(CFG)},
               answers={"AUTOPILOT_VERSION request": "no answer", "RUN_PREARM_CHECKS":
                        "no answer", "TIMESYNC": "5 of 5 answered"}, commands_answered=5)
    c = _by_name(obs)["commands answered"]
    assert c.status == WARN and "only TIMESYNC" in c.reason


@pytest.mark.parametrize("which", ["param", "version"])
def test_a_parameter_read_or_autopilot_version_is_a_pass(which):
    params = {n: None for n in param_names(CFG)}
    answers = {"AUTOPILOT_VERSION request": "no answer", "TIMESYNC": "0 of 5 answered"}
    if which == "param":
        params["RTL_ALT"] = 4000.0
    else:
        answers["AUTOPILOT_VERSION request"] = "ACCEPTED"
    c = _by_name(_obs(params=params, answers=answers, timesync=0))["commands answered"]
    assert c.status == PASS, c.reason


def test_nothing_answered_is_a_fail():
    obs = _obs(params={n: None for n in param_names(CFG)},
               answers={"AUTOPILOT_VERSION request": "no answer"}, timesync=0)
    assert _by_name(obs)["commands answered"].status == FAIL


# ------------------------------------- issue 29 item 8c: flyer's ids and the vehicle's GCS
def test_flyers_default_ids_are_its_own_not_qgroundcontrols():
    v = load_config(ROOT / "configs" / "field.yaml").vehicle
    assert (v.source_system, v.source_component) == (251, 190)  # QGC, Mission Planner: 255
    assert CFG.vehicle.source_system == 251 and CFG.sim.params["MAV_GCS_SYSID"] == 251


@pytest.mark.parametrize(("over", "words"), [
    ({"MAV_GCS_SYSID": 255.0}, "watches system 255 (MAV_GCS_SYSID), not flyer's 251"),
    ({"MAV_GCS_SYSID": 252.0, "MAV_GCS_SYSID_HI": 255.0}, "watches system 252..255"),
])  # fmt: skip
def test_a_gcs_failsafe_that_watches_another_system_is_a_warn(over, words):
    c = _by_name(_obs(_params(**over)))["parameters"]
    assert c.status == WARN and words in c.reason, c.reason
    assert "set MAV_GCS_SYSID 251" in c.reason


def test_old_firmwares_sysid_mygcs_is_read_and_a_range_with_flyer_passes():
    old = {n: v for n, v in _params(SYSID_MYGCS=255.0).items()
           if n not in ("MAV_GCS_SYSID", "MAV_GCS_SYSID_HI")}  # fmt: skip
    c = _by_name(_obs(old))["parameters"]
    assert c.status == WARN and "(SYSID_MYGCS), not flyer's 251" in c.reason, c.reason
    ranged = _by_name(_obs(_params(MAV_GCS_SYSID=250.0, MAV_GCS_SYSID_HI=255.0)))["parameters"]
    assert ranged.status == PASS, ranged.reason
    off = _by_name(_obs(_params(FS_GCS_ENABLE=0.0, MAV_GCS_SYSID=255.0)))["parameters"]
    assert "not flyer's" not in off.reason  # off already says what matters


def test_another_system_with_flyers_id_on_the_link_is_a_warn():
    link = _by_name(_obs(own_id_packets=7))["link"]
    assert link.status == WARN
    assert any("another system on the link uses flyer's system id 251" in n and "7 packets"
               in n for n in link.notes), link.notes  # fmt: skip
    assert not [n for n in _by_name(_obs())["link"].notes if "flyer's system id" in n]


def test_an_envelope_with_limits_not_read_is_a_warn_naming_them():
    """With no answer for the climb and descent limits (no link, or a vehicle that did
    not answer them), the envelope said PASS "the vehicle's limits leave a bank of 38.8
    deg": a bank computed partly from the config's own limits. A WARN now, naming each
    limit not read (tests/preflight/test_preflight.py: the simulator answers all: PASS)."""
    assert "unknown" not in _by_name(_obs())["envelope"].reason  # every limit answered
    unread = ("WPNAV_SPEED_UP", "WPNAV_SPEED_DN")  # not in sim.yaml's vehicle.params
    params = {n: v for n, v in _params().items() if n not in unread}
    env = _by_name(_obs(params=params))["envelope"]
    assert env.status == WARN, env.reason
    assert all(n in env.reason for n in unread)
    assert "2 of the vehicle's limits unknown" in env.reason and "bank of" in env.reason
