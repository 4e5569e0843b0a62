"""`flyer radio` against the emulated SiK pair on a pty, the simulated vehicle behind it.

Each test asserts on what the radios hold afterwards (their flash and what they run, as
the emulator has them) and on the one line the person reads. They take real time: the
firmware's guard seconds, its reboots and the TDM rounds are the radios' own.
"""

import asyncio
import os
import signal

from flyer import sik_params as sp
from flyer.latency.pair import AIR, GROUND
from flyer.radio.journal import Journal

STOCK = sp.boot_values(sp.DEFAULTS)


def runs(rig, end: int) -> dict:
    return rig.emu.pair.radios[end].running


def holds_profile(rig) -> bool:
    g, a = runs(rig, GROUND), runs(rig, AIR)
    return (g["AIR_SPEED"] == a["AIR_SPEED"] == 250 and g["MAX_WINDOW"] == a["MAX_WINDOW"] == 8
            and g["SERIAL_SPEED"] == 115 and a["SERIAL_SPEED"] == 57)


async def test_apply_then_restore_leaves_both_radios_as_found(sik_rig, capsys):
    assert await sik_rig.radio("apply") == 0
    out = capsys.readouterr().out
    assert "applied and read back" in out
    assert holds_profile(sik_rig) and sik_rig.emu.pair.linked
    assert sik_rig.saved()["ground"]["MAX_WINDOW"] == 8  # saved: it survives a power cycle
    assert Journal.load(sik_rig.journal, "").before["remote"]["AIR_SPEED"] == 64
    assert await sik_rig.radio("restore") == 0
    assert "restored and read back" in capsys.readouterr().out
    for end in (GROUND, AIR):
        assert runs(sik_rig, end) == STOCK
    assert sik_rig.emu.pair.linked and not sik_rig.journal.exists()


async def test_the_remote_out_of_reach_changes_nothing_on_the_local_radio(sik_rig, capsys):
    sik_rig.emu.set_air_in_range(False)
    before = sik_rig.saved()
    assert await sik_rig.radio("apply") == 1
    err = capsys.readouterr().err
    assert "out of reach" in err and "nothing was changed on the local radio" in err
    assert sik_rig.saved() == before
    assert sik_rig.emu.pair.radios[GROUND].live == STOCK  # not even in RAM


async def test_a_value_the_firmware_refuses_saves_nothing(sik_rig, capsys):
    cfg = sik_rig.config()
    # past the config's own check (a board whose firmware differs would refuse it there)
    vehicle = cfg.vehicle.model_copy(update={"radio_profile": {"AIR_SPEED": 128,
                                                               "MAX_WINDOW": 200}})
    cfg = cfg.model_copy(update={"vehicle": vehicle})
    before = sik_rig.saved()
    assert await sik_rig.radio("apply", cfg=cfg) == 1
    err = capsys.readouterr().err
    assert "refused MAX_WINDOW=200" in err and "nothing was saved" in err
    assert sik_rig.saved() == before
    assert runs(sik_rig, GROUND) == runs(sik_rig, AIR) == STOCK and sik_rig.emu.pair.linked


async def test_ctrl_c_after_the_remote_saved_then_apply_again_finishes(sik_rig, capsys):
    loop = asyncio.get_running_loop()

    def ctrl_c(end: int) -> None:
        if end == AIR:  # the remote's RT&W is done: the person presses Ctrl-C
            loop.call_soon(os.kill, os.getpid(), signal.SIGINT)

    sik_rig.emu.on_save = ctrl_c
    assert await sik_rig.radio("apply") == 1
    err = capsys.readouterr().err
    assert "interrupted" in err
    # the remote saved; flyer had sent RT&W but not yet seen its OK: it says so
    assert "remote radio: the settings it had before this apply; the new settings in RAM " \
        "and perhaps saved (RT&W sent, its answer not seen)" in err
    assert sik_rig.emu.pair.linked  # neither rebooted: the pair still talks
    sik_rig.emu.on_save = None
    assert await sik_rig.radio("apply") == 0
    assert holds_profile(sik_rig)
    # restore goes back to what the first apply found, not to the half-done state
    assert await sik_rig.radio("restore") == 0
    assert runs(sik_rig, GROUND) == runs(sik_rig, AIR) == STOCK


async def test_the_remote_lost_between_its_save_and_the_locals_is_recovered(sik_rig, capsys):
    def lose_remote(data: bytes) -> None:
        if data.startswith(b"ATS") and sik_rig.emu.pair.radios[AIR].saves:
            sik_rig.emu.set_air_in_range(False)  # its RT&W done, the local's not yet

    sik_rig.emu.on_host_write = lose_remote
    assert await sik_rig.radio("apply", link_timeout=4.0) == 1
    err = capsys.readouterr().err
    assert "the link did not come back" in err
    assert "local radio: the new settings, saved and running" in err
    # the remote never heard its RTZ: saved the profile, runs the stock settings
    assert runs(sik_rig, AIR)["MAX_WINDOW"] == 131 and runs(sik_rig, GROUND)["MAX_WINDOW"] == 8
    sik_rig.emu.on_host_write = None
    sik_rig.emu.set_air_in_range(True)  # back in reach, not power-cycled
    assert await sik_rig.radio("restore", link_timeout=8.0) == 0
    out = capsys.readouterr().out
    assert "to find it" in out and "the link is back" in out
    assert runs(sik_rig, GROUND) == runs(sik_rig, AIR) == STOCK
    assert sik_rig.saved()["air"]["MAX_WINDOW"] == 131


async def test_a_port_with_no_radio_and_the_wrong_baud_are_one_line_each(sik_rig, capsys, tmp_path):
    from types import SimpleNamespace

    from flyer.commands.radio import radio_main

    master, slave = os.openpty()
    try:
        cfg = sik_rig.config()
        args = SimpleNamespace(journal=tmp_path / "j.json", baud=57600, link_timeout=5, json=False)
        assert await radio_main("show", cfg, os.ttyname(slave), args) == 1
        err = capsys.readouterr().err
        assert "no SiK radio on" in err and "nothing at all came back" in err
    finally:
        os.close(master)
        os.close(slave)
    # the radio runs 57600; opened at 115200 only, what comes back is noise
    args = SimpleNamespace(journal=tmp_path / "j.json", baud=115200, link_timeout=5, json=False)
    assert await radio_main("show", sik_rig.config(), sik_rig.emu.pty_path, args) == 1
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "at 115200 baud" in err[0] and "no OK after +++" in err[0]


async def test_the_air_radio_and_the_autopilots_port_change_together_and_back(sik_rig, capsys):
    cfg = sik_rig.config(radio_air_serial_speed=115, radio_autopilot_port="SERIAL1")
    vehicle = sik_rig.vehicle
    assert await sik_rig.radio("apply", cfg=cfg) == 0
    assert "the vehicle is heard through the air radio at 115200 baud" in capsys.readouterr().out
    assert vehicle.params["SERIAL1_BAUD"] == 115 and vehicle.telem_baud() == 115200
    assert runs(sik_rig, AIR)["SERIAL_SPEED"] == 115
    # the air radio reset to 57600 behind flyer's back (its flash and a reboot): the two
    # rates are split, the vehicle unheard; restore finds it at the rate the journal knows
    air = sik_rig.emu.pair.radios[AIR]
    air.saved["SERIAL_SPEED"] = 57
    air.execute("ATZ", sik_rig.emu.pair.now_s)
    await asyncio.sleep(4.0)
    assert runs(sik_rig, AIR)["SERIAL_SPEED"] == 57 and vehicle.telem_baud() == 115200
    assert await sik_rig.radio("restore", cfg=cfg) == 0
    out = capsys.readouterr().out
    assert "the vehicle is not heard: setting the air radio to 115200 baud" in out
    assert "the vehicle is heard again" in out
    assert "the vehicle is heard through the air radio at 57600 baud" in out
    assert vehicle.params["SERIAL1_BAUD"] == 57 and vehicle.telem_baud() == 57600
    assert runs(sik_rig, GROUND) == runs(sik_rig, AIR) == STOCK


def test_a_port_that_is_not_there_is_one_line_exit_2_without_listening(tmp_path, capsys):
    """It listened 3 s for a heartbeat on the missing port ("whether it is armed cannot be
    known ...; going on"), then said "cannot open" with exit 1, which means "the radios did
    not do it"; a missing port is the config's or the cable's: exit 2, nothing else said."""
    import json

    from flyer.cli import main

    missing = tmp_path / "ttyUSB9"
    cfg = tmp_path / "rig.yaml"
    cfg.write_text(json.dumps({"vehicle": {"link": f"serial:{missing}:57600",
                                           "radio_profile": {"MAX_WINDOW": 8}}}))
    for action in ("show", "apply"):
        code = main(["radio", action, "--config", str(cfg), "--journal",
                     str(tmp_path / "journal.json")])
        out, err = capsys.readouterr()
        assert code == 2, (out, err)
        assert out == "" and err.strip().splitlines() == [
            f"flyer radio {action}: {missing}: no such device (the radio unplugged, or the path "
            "wrong?)"]
