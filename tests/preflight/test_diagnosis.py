"""The pure judgements of flyer/vehicle/diagnosis.py: each cause, named from the facts."""

from flyer.vehicle.diagnosis import FAIL, PASS, WARN, LinkFacts, ignored_cause, signing_verdict


def facts(**kw):
    base = dict(we_sign=False, signed_in=0, good_signatures=0, bad_signatures=0, rejected=0,
                vehicle_packets=100, vehicle_heartbeats=10, other_autopilots=(),
                target_component_seen=True, commands_sent=4, commands_answered=0)
    base.update(kw)
    return LinkFacts(**base)


def test_signing_verdicts():
    assert signing_verdict(facts(signed_in=50))[0] == FAIL  # the vehicle signs, flyer not
    assert "flyer has no key" in signing_verdict(facts(signed_in=50))[1]
    s, r = signing_verdict(facts(we_sign=True, rejected=40, vehicle_packets=0))
    assert s == FAIL and "flyer signs but the vehicle does not" in r
    s, r = signing_verdict(facts(we_sign=True, signed_in=40, bad_signatures=40, rejected=40))
    assert s == FAIL and r.startswith("key mismatch")
    s, r = signing_verdict(facts(we_sign=True, signed_in=40, good_signatures=40))
    assert s == PASS and "same key" in r
    assert signing_verdict(facts(we_sign=True, signed_in=50, good_signatures=45,
                                 bad_signatures=5))[0] == WARN
    assert signing_verdict(facts())[0] == PASS  # unsigned both ways


def test_ignored_causes():
    assert ignored_cause(facts(signed_in=50)).startswith("signing: ")
    wrong = ignored_cause(facts(vehicle_heartbeats=0, vehicle_packets=0,
                                other_autopilots=((3, 1),)))
    assert wrong.startswith("wrong target system") and "system 3 component 1" in wrong
    assert ignored_cause(facts(target_component_seen=False)).startswith("wrong target component")
    assert ignored_cause(facts(remote_rssi=0)).startswith("a one-way radio")
    assert "one-way radio or cable" in ignored_cause(facts(remote_rssi=120))
    assert ignored_cause(facts(vehicle_packets=0, vehicle_heartbeats=0)).startswith("nothing")
