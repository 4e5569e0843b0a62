"""Preflight's `radios` check on crafted readings of the two SiK radios: PASS at the rig's
profile with the model's one-way latency, WARN off it (naming what differs), when the
remote does not answer, and when the radios were not read (the reason said)."""

from flyer import sik_params as sp
from flyer.config import Config
from flyer.preflight.checks import check_link, check_radios, run_checks
from flyer.preflight.observation import Observation
from flyer.preflight.result import FAIL, PASS, WARN
from flyer.radio.reading import PairReading, RadioReading, RadiosSeen

PROFILE = {"AIR_SPEED": 250, "MAX_WINDOW": 8, "SERIAL_SPEED": 115}
CFG = Config.model_validate({"vehicle": {"link": "serial:/dev/ttyUSB0:115200",
                                         "radio_profile": PROFILE}})


def seen(local: dict, remote: dict | None) -> RadiosSeen:
    reading = PairReading("/dev/ttyUSB0", 115200,
                          RadioReading("SiK 2.2 on HM-TRP", sp.boot_values(local)),
                          None if remote is None else RadioReading(
                              "SiK 2.2 on HM-TRP", sp.boot_values(remote)))  # fmt: skip
    return RadiosSeen("/dev/ttyUSB0", reading)


def test_at_the_profile_it_passes_with_the_models_latency():
    ground = {**sp.DEFAULTS, **PROFILE}
    air = {**sp.DEFAULTS, "AIR_SPEED": 250, "MAX_WINDOW": 8}
    c = check_radios(CFG, Observation(radios=seen(ground, air)))
    assert c.status == PASS, c
    assert "hand -> vehicle p50" in c.reason
    assert c.details["model"]["up_p50_ms"] < 40 and c.details["model"]["down_lost_pct"] < 1


def test_stock_radios_warn_with_what_differs_and_that_the_stream_does_not_fit():
    c = check_radios(CFG, Observation(radios=seen(dict(sp.DEFAULTS), dict(sp.DEFAULTS))))
    assert c.status == WARN
    text = " ".join(c.notes)
    assert "the local radio differs" in text and "SERIAL_SPEED (profile 115)" in text
    assert "the remote radio differs" in text and "SERIAL_SPEED" not in text.split(
        "the remote radio differs")[1]  # the air radio's serial rate is not the profile's
    assert "does not fit" in text


def test_unread_or_out_of_reach_is_a_warning_that_says_so():
    out = check_radios(CFG, Observation(radios=seen(dict(sp.DEFAULTS), None)))
    assert out.status == WARN and "does not answer over the air" in out.reason
    armed = RadiosSeen("/dev/ttyUSB0", problem="not read: the vehicle reports itself armed")
    c = check_radios(CFG, Observation(radios=armed))
    assert c.status == WARN and "armed" in c.reason


def test_no_radio_line_when_the_radios_were_not_looked_at():
    names = [c.name for c in run_checks(CFG, Observation())]
    assert "radios" not in names


def _found_at(baud: int, link_baud: int) -> RadiosSeen:
    stock = sp.boot_values(dict(sp.DEFAULTS))
    reading = PairReading("/dev/ttyUSB0", baud, RadioReading("SiK 2.2 on HM-TRP", stock),
                          RadioReading("SiK 2.2 on HM-TRP", stock))  # fmt: skip
    return RadiosSeen("/dev/ttyUSB0", reading, link_baud=link_baud)


def test_a_ground_radio_at_another_baud_than_the_link_fails_naming_both_and_the_fixes():
    """Stock radios (57600) under a link at 115200: preflight printed the radio's info
    line, then "FAIL link ... (is ... the baud rate right?)" as a guess. flyer knows: the
    radios check fails with both bauds and both fixes (`flyer run` refuses this link), and
    the link check names it as the likely cause."""
    obs = Observation(radios=_found_at(57600, 115200), link_url="serial:/dev/ttyUSB0:115200")
    c = check_radios(CFG, obs)
    assert c.status == FAIL
    said = ("the ground radio on /dev/ttyUSB0 answered at 57600 baud, not vehicle.link's "
            "115200: flyer would hear nothing through it (noise both ways); set "
            "vehicle.link's baud to 57600, or run `flyer radio apply` to put the ground "
            "radio at 115200")
    assert said in c.notes
    link = check_link(CFG, obs)
    assert link.status == FAIL and f"(likely cause: {said})" in link.reason
    assert "is the vehicle powered" not in link.reason


def test_the_same_baud_or_an_unknown_one_claims_nothing():
    same = Observation(radios=_found_at(115200, 115200))
    assert all("answered at" not in n for n in check_radios(CFG, same).notes)
    assert "the baud rate right?" in check_link(CFG, same).reason  # still only a guess
    assert _found_at(57600, 0).baud_problem(PROFILE) is None  # the link's baud not known


def test_the_other_fix_is_what_apply_can_do_for_the_profile():
    seen = _found_at(57600, 115200)
    assert "add SERIAL_SPEED: 115 to vehicle.radio_profile and run `flyer radio apply`" in (
        seen.baud_problem({"MAX_WINDOW": 8}) or "")
    odd = _found_at(57600, 100000).baud_problem({})
    assert odd is not None and "100000 is no rate a SiK radio runs" in odd
