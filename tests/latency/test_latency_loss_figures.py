"""`flyer latency-test`'s loss figures: what they count, and what they do not claim.

A saturated radio's uplink once read 0.0 % (only the commands between the first and the
newest the far end reported were counted); a link where nothing came back read "up
100.0" (a dead downlink or no far end at all cannot be told from a lost uplink)."""

import json
import re
import socket

from flyer.cli import main
from flyer.commands.latency_sweep import _one_line
from flyer.latency.sweep import SweepStep

MS = 1_000_000


def _feedback_step(sent: int, steady_from_seq: int = 0) -> SweepStep:
    step = SweepStep(10.0, sent - steady_from_seq, 21, 56, steady_from_seq=steady_from_seq)
    for seq in range(sent):
        step.on_sent(seq, seq * 100 * MS)
    return step


def _report(step: SweepStep, fb_seq: int, seq: int, seen: int) -> None:
    assert step.on_feedback(fb_seq, seq, seq * 100 * MS, seen, (seq * 100 + 60) * MS) == "ok"


def test_the_uplink_counts_every_steady_command_the_unreported_tail_too():
    """10 commands; the far end reports seeing 0, 2 (1 lost) and 3, then nothing comes
    back: commands 4-9 were lost or are still queued. All 10 are the uplink's."""
    step = _feedback_step(10)
    _report(step, 0, 0, 1)
    _report(step, 1, 2, 2)
    _report(step, 2, 3, 3)
    up = step.result()["uplink"]
    assert (up["sent"], up["lost"], up["loss_pct"]) == (10, 7, 70.0)
    assert up["unreported"] == 6


def test_the_warm_up_s_misses_stay_out_of_the_steady_state():
    """Commands 0-4 warm up (1 and 2 lost), 5-14 are steady (7 lost): one steady loss."""
    step = _feedback_step(15, steady_from_seq=5)
    seen = 0
    for fb, seq in enumerate([0, 3, 4, 5, 6, 8, 9, 10, 11, 12, 13, 14]):
        seen += 1
        _report(step, fb, seq, seen)
    row = step.result()
    up = row["uplink"]
    assert (up["sent"], up["lost"], up["loss_pct"]) == (10, 1, 10.0)  # as before the fix
    assert row["downlink"]["lost"] == 0
    assert up["unreported"] == 0 and row["nothing_back"] is False


def test_nothing_back_leaves_both_directions_unknown():
    row = _feedback_step(5).result()
    assert row["uplink"]["loss_pct"] is None and row["loss_pct"] is None  # not 100 %
    assert row["uplink"] == {"sent": 5, "lost": None, "unreported": None, "loss_pct": None}
    assert row["downlink"]["loss_pct"] is None and row["downlink"]["sent"] is None
    assert row["nothing_back"] is True
    line = _one_line(row, "is `flyer echo` running at the far end?")
    assert line == "5 sent, nothing came back (is `flyer echo` running at the far end?)"
    # the echo protocol's loss is its own definition (commands not back): still 100 %
    echo = SweepStep(10.0, 5, 21)
    for seq in range(5):
        echo.on_sent(seq, seq * MS)
    assert echo.result()["loss_pct"] == 100.0 and echo.result()["nothing_back"] is True


def test_a_saturated_radio_shows_its_uplink_loss(tmp_path, capsys):
    """21-byte commands at 30 Hz (630 B/s) into a 7 kbit/s SiK (175 B/s each way): the
    uplink cannot carry them, and its figure says so."""
    out = tmp_path / "sat.json"
    code = main(["latency-test", "--air-rate-kbps", "7", "--rates", "30", "--seconds", "4",
                 "--warmup", "0", "--json", str(out)])  # fmt: skip
    assert code == 0
    (row,) = json.loads(out.read_text())["devices"][0]["rows"]
    up = row["uplink"]
    assert up["sent"] == row["sent"] == 120
    assert up["lost"] > 0 and up["loss_pct"] > 0 and row["loss_pct"] > 0
    assert 0 < up["unreported"] <= up["lost"]
    assert "never reported back, counted lost" in capsys.readouterr().err


def test_nothing_back_over_udp_says_so_and_exits_1(tmp_path, capsys):
    """A loopback UDP port that takes the commands and never answers (no `flyer echo`)."""
    silent = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    silent.bind(("127.0.0.1", 0))
    port = silent.getsockname()[1]
    out = tmp_path / "none.json"
    try:
        code = main(["latency-test", "--link", f"udp:127.0.0.1:{port}", "--rates", "30",
                     "--seconds", "1", "--warmup", "0", "--json", str(out)])  # fmt: skip
    finally:
        silent.close()
    captured = capsys.readouterr()
    assert code == 1
    assert "30 sent, nothing came back (is `flyer echo` running at the far end?)" in captured.err
    assert f"nothing came back over udp:127.0.0.1:{port} at any frequency" in captured.err
    assert "up 100" not in captured.err and "100.0" not in captured.out
    assert "Traceback" not in captured.err
    (row,) = json.loads(out.read_text())["devices"][0]["rows"]
    assert row["loss_pct"] is None and row["uplink"]["loss_pct"] is None
    assert row["downlink"]["loss_pct"] is None


def test_the_size_help_says_what_each_mode_accepts(capsys):
    try:
        main(["latency-test", "--help"])
    except SystemExit as exit_:
        assert exit_.code == 0
    text = re.sub(r"\s+", " ", capsys.readouterr().out)
    assert "21..255 with feedback (the default), 18..255 with --reply-size 0" in text
    assert "exit status: 0 measured; 1 nothing came back" in text
    # and the checks are those: 20 refused with feedback, 18 taken with the echo (the
    # run then stops at the unwritable --json, the next check, before sending anything)
    assert main(["latency-test", "--size", "20"]) == 2
    assert "--size: must be 21..255 bytes" in capsys.readouterr().err
    assert main(["latency-test", "--size", "18", "--reply-size", "0",
                 "--json", "/nonexistent/dir/x.json"]) == 2  # fmt: skip
    assert "--json /nonexistent/dir/x.json: no such directory" in capsys.readouterr().err
