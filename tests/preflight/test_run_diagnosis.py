"""`flyer run` says once, plainly, why the vehicle ignores it (flyer/vehicle/diagnosis.py),
against the simulated vehicle holding a signing key (or not) over loopback."""

import structlog

from flyer.daemon import Phase
from flyer.link.signing import enable_signing

KEY = bytes(range(32))
OTHER = bytes(range(1, 33))


def _warnings(logs):
    return [e["event"] for e in logs if e.get("log_level") == "warning"]


async def test_a_signing_vehicle_and_an_unsigned_flyer_is_named(fly, make_config):
    # the field day: the vehicle holds a key (SETUP_SIGNING), flyer has none
    with structlog.testing.capture_logs() as logs:
        flight = await fly(make_config(), signing_key=KEY)
        await flight.until(lambda: flight.daemon.session is not None
                           and flight.daemon.session.watch.said is not None, 30, "the line")
        summary = await flight.finish()
    said = [w for w in _warnings(logs) if w.startswith("the vehicle ignores flyer")]
    assert said == [flight.daemon.session.watch.said]  # once, not per retry
    assert "the vehicle signs its packets" in said[0] and "safety.signing_key_file" in said[0]
    # what the vehicle did with flyer's packets: dropped every one for its signing
    assert flight.vehicle.signing.counts()["rejected"] > 3
    assert flight.vehicle.mode.name != "GUIDED" and not flight.vehicle.setpoints_obeyed()
    assert summary["vehicle_params"]["failed"]
    assert summary["link"]["ignored_because"] == said[0]  # in the summary and flight folder


async def test_a_signing_flyer_and_an_unsigned_vehicle_is_named(fly, make_config, tmp_path):
    key = tmp_path / "flyer.key"
    key.write_bytes(KEY)
    with structlog.testing.capture_logs() as logs:
        flight = await fly(make_config(safety={"signing_key_file": str(key)}))
        await flight.until(lambda: flight.daemon.session is not None
                           and flight.daemon.session.watch.said is not None, 30, "the line")
        await flight.finish()
    said = [w for w in _warnings(logs) if "drops every packet" in w]
    assert said == [flight.daemon.session.watch.said]
    assert "flyer signs but the vehicle does not" in said[0]
    assert flight.daemon.phase == Phase.WAITING


async def test_a_key_mismatch_is_named(fly, make_config, tmp_path):
    key = tmp_path / "flyer.key"
    key.write_bytes(KEY)
    with structlog.testing.capture_logs() as logs:
        flight = await fly(make_config(safety={"signing_key_file": str(key)}), signing_key=OTHER)
        await flight.until(lambda: flight.daemon.session is not None
                           and flight.daemon.session.watch.said is not None, 30, "the line")
        await flight.finish()
    said = [w for w in _warnings(logs) if "key mismatch" in w]
    assert said == [flight.daemon.session.watch.said]
    assert flight.vehicle.signing.counts()["bad_signature"] > 0


async def test_the_same_key_flies_and_says_nothing(fly, make_config, tmp_path):
    key = tmp_path / "flyer.key"
    key.write_bytes(KEY)
    with structlog.testing.capture_logs() as logs:
        flight = await fly(make_config(safety={"signing_key_file": str(key)}), signing_key=KEY)
        await flight.until(lambda: flight.daemon.phase == Phase.STEER, 30, "steering")
        summary = await flight.finish()
    assert flight.daemon.session.watch.said is None
    assert not [w for w in _warnings(logs) if "ignores" in w or "drops every" in w]
    assert summary["link"]["signing"]["good"] > 50
    assert flight.vehicle.signing.counts()["good"] > 50


async def test_setup_signing_turns_it_on_and_a_zero_key_off(sim_vehicle_gcs):
    vehicle, gcs_codec, send = sim_vehicle_gcs
    assert not vehicle.signing.enabled
    send(gcs_codec.setup_signing_encode(1, 1, list(KEY), 0))
    await _until(lambda: vehicle.signing.enabled)
    # from now on the vehicle signs, and an unsigned packet is dropped
    enable_signing(gcs_codec, KEY)
    send(gcs_codec.setup_signing_encode(1, 1, [0] * 32, 0))
    await _until(lambda: not vehicle.signing.enabled)
    assert vehicle.signing.setups == 2


async def _until(pred, timeout_s=5.0):
    import asyncio

    end = asyncio.get_running_loop().time() + timeout_s
    while not pred():
        assert asyncio.get_running_loop().time() < end, "not within the timeout"
        await asyncio.sleep(0.02)
