"""MAVLink 2 signing: flyer signs what it sends and rejects the unsigned."""

import pytest
from pymavlink.dialects.v20 import ardupilotmega as mav

from flyer.daemon import Phase
from flyer.link.signing import SigningKeyError, enable_signing, load_signing_key

KEY = bytes(range(32))


def test_key_file_forms(tmp_path):
    raw = tmp_path / "raw.key"
    raw.write_bytes(KEY)
    hexed = tmp_path / "hex.key"
    hexed.write_text(KEY.hex() + "\n")
    assert load_signing_key(raw) == KEY == load_signing_key(hexed)
    bad = tmp_path / "bad.key"
    bad.write_text("secret passphrase")
    with pytest.raises(SigningKeyError) as err:
        load_signing_key(bad)
    assert "secret" not in str(err.value) and "32 raw bytes or 64 hex digits" in str(err.value)
    with pytest.raises(SigningKeyError, match="cannot read"):
        load_signing_key(tmp_path / "missing.key")


def test_signed_packets_carry_a_signature_and_unsigned_are_rejected():
    a = mav.MAVLink(None, srcSystem=255, srcComponent=190)
    enable_signing(a, KEY)
    signed = a.heartbeat_encode(6, 8, 0, 0, 0).pack(a)
    assert signed[2] & 0x01 and len(signed) == 12 + 9 + 13  # incompat flag, 13-byte block
    b = mav.MAVLink(None)
    b.robust_parsing = True
    enable_signing(b, KEY)
    assert b.parse_buffer(signed)[0].get_type() == "HEARTBEAT"
    plain = mav.MAVLink(None, srcSystem=1, srcComponent=1)
    unsigned = plain.heartbeat_encode(2, 3, 0, 4, 3).pack(plain)
    assert b.parse_buffer(unsigned)[0].get_type() == "BAD_DATA"
    radio = plain.radio_status_encode(200, 190, 80, 20, 30, 0, 0).pack(plain)
    assert b.parse_buffer(radio)[0].get_type() == "RADIO_STATUS"  # the SiK radio's own
    other_key = mav.MAVLink(None)
    enable_signing(other_key, bytes(32))
    other_key.robust_parsing = True
    assert other_key.parse_buffer(signed)[0].get_type() == "BAD_DATA"


async def test_an_unsigned_vehicle_is_not_listened_to(fly, make_config, tmp_path):
    key = tmp_path / "flyer.key"
    key.write_bytes(KEY)
    # a vehicle that streams unasked (SR0_ rates set, as many SITL setups have): nothing
    # flyer could sign or ask for, only telemetry it must not listen to
    streams = {f"SR0_{s}": 4.0 for s in ("EXT_STAT", "POSITION", "EXTRA1", "EXTRA2", "EXTRA3")}
    flight = await fly(make_config(safety={"signing_key_file": str(key)},
                                   sim={"params": streams}))
    await flight.until(
        lambda: flight.daemon.session is not None
        and flight.daemon.session.endpoint.mav.signing.reject_count > 10,
        5, "rejections",
    )
    summary = await flight.finish()
    assert flight.daemon.phase == Phase.WAITING
    assert summary["commands_sent"] == 0
    assert summary["link"]["signing"]["rejected"] > 10
    assert summary["link"]["bad_packets"] > 10


async def test_a_signed_vehicle_flies(fly, make_config, tmp_path, capsys):
    key = tmp_path / "flyer.key"
    key.write_bytes(KEY)
    flight = await fly(make_config(safety={"signing_key_file": str(key)}))
    enable_signing(flight.vehicle._ep.mav, KEY)  # the vehicle holds the key (SETUP_SIGNING)
    await flight.until(lambda: flight.daemon.phase == Phase.STEER, 20, "steering")
    summary = await flight.finish()
    sig = summary["link"]["signing"]
    assert sig["good"] > 50 and sig["rejected"] == 0
    # the vehicle verified flyer's signatures (it rejects unsigned now) and obeyed
    assert flight.vehicle._ep.mav.signing.goodsig_count > 50
    assert any(r.outcome == "ok" for r in flight.vehicle.setpoints)
    out = capsys.readouterr()
    assert KEY.hex() not in out.out + out.err
