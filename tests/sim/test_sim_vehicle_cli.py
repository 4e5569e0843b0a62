"""`flyer sim-vehicle`'s refusals: what --sik-radio PATH may replace (only a stale link of
its own to a pty: it unlinked whatever was there, a file, a device as root, and gave a
traceback for a directory or a missing parent), --link sim, and the --sik-* options
without --sik-radio (silently ignored). Each is one line and exit 2, before anything
starts."""

import asyncio
import os

import pytest

from flyer.cli import main
from flyer.latency import sik_pty


def _refused(capsys: pytest.CaptureFixture[str], argv: list[str]) -> str:
    # port 0: the unfixed code starts a vehicle here, and must not take a fixed port
    code = main(["sim-vehicle", "--link", "tcpin:127.0.0.1:0", *argv, "--duration", "0.5",
                 "--loop", "asyncio"])
    err = capsys.readouterr().err.strip().splitlines()
    assert code == 2, err
    assert len(err) == 1, err
    return err[0]


def test_a_regular_file_at_the_radio_path_is_kept_and_refused(capsys, tmp_path):
    path = tmp_path / "notes.txt"
    path.write_text("hi\n")
    line = _refused(capsys, ["--sik-radio", str(path)])
    assert "--sik-radio" in line and "a regular file" in line
    assert path.read_text() == "hi\n"  # not deleted, not replaced


@pytest.mark.parametrize("kind", ["directory", "missing parent", "special file",
                                  "foreign link"])
def test_anything_but_a_stale_pty_link_is_refused_in_one_line(capsys, tmp_path, kind):
    # never a real device here: on the unfixed code, as root, it would be unlinked
    target = {"directory": tmp_path, "missing parent": tmp_path / "nodir" / "x",
              "special file": tmp_path / "fifo", "foreign link": tmp_path / "link"}[kind]
    if kind == "special file":
        os.mkfifo(target)
    if kind == "foreign link":
        (tmp_path / "mine.txt").write_text("keep")
        target.symlink_to(tmp_path / "mine.txt")
    line = _refused(capsys, ["--sik-radio", str(target)])
    assert line.startswith("flyer sim-vehicle: --sik-radio: ")
    assert tmp_path.is_dir()
    if kind == "special file":
        assert "special file" in line and target.is_fifo()
    if kind == "foreign link":
        assert "not to a pseudo-terminal" in line and os.readlink(target) == str(
            tmp_path / "mine.txt")


def test_a_stale_link_to_a_pty_is_replaced_and_removed_at_the_end(capsys, tmp_path):
    """An earlier run's link, left behind (its pty long closed), is the one thing replaced."""
    path = tmp_path / "flyer-sik"
    path.symlink_to("/dev/pts/999999")
    code = main(["sim-vehicle", "--sik-radio", str(path), "--duration", "0.5",
                 "--loop", "asyncio"])
    out = capsys.readouterr().out
    assert code == 0
    assert f"ground radio: {path} -> /dev/pts/" in out and "/dev/pts/999999" not in out
    assert not path.is_symlink()  # ours, removed at the end


def test_the_emulator_itself_refuses_to_replace_a_file(tmp_path):
    """Whoever starts the emulator with a link_path (not only sim-vehicle) gets the same
    protection: the pty is closed again and the file stays."""
    path = tmp_path / "data.bin"
    path.write_bytes(b"\x00\x01")

    async def start() -> None:
        await sik_pty.SikRadioEmulator(link_path=path).run()

    with pytest.raises(sik_pty.LinkPathError, match="a regular file"):
        asyncio.run(start())
    assert path.read_bytes() == b"\x00\x01"


def test_link_sim_says_what_link_wants_here(capsys):
    line = _refused(capsys, ["--link", "sim"])
    assert "start the simulated vehicle first" not in line
    assert "tcpin:" in line and "udpin:" in line and "udpout:" in line


@pytest.mark.parametrize("option", [["--sik-flash", "radios.json"], ["--sik-firmware", "1.9"]])
def test_a_sik_option_without_sik_radio_is_refused_not_ignored(capsys, option):
    line = _refused(capsys, option)
    assert f"{option[0]} only with --sik-radio" in line
