"""benchmarks/soak.py: its fits, its /proc reads, and a short soak that must run."""

import os

import pytest

from benchmarks import soak


def test_the_slope_is_a_least_squares_line():
    xs = [0.0, 1.0, 2.0, 3.0, 4.0]
    assert soak.slope(xs, [5.0 + 2.0 * x for x in xs]) == pytest.approx(2.0)
    assert soak.slope(xs, [1.0, -1.0, 1.0, -1.0, 1.0]) == pytest.approx(0.0)
    assert soak.slope([1.0, 2.0], [1.0, 2.0]) is None  # too few points to say
    assert soak.slope([1.0, 1.0, 1.0], [1.0, 2.0, 3.0]) is None


def _samples(rss_kb_at, minutes=20, every_s=15.0):
    n = int(minutes * 60 / every_s) + 1
    return [soak.Sample(i * every_s, rss_kb_at(i * every_s), 0.06 * i * every_s, 3 + (i > 0) * 30,
                        int(9000 * i * every_s)) for i in range(n)]  # fmt: skip


def test_a_window_filling_early_is_a_small_slope_and_a_leak_is_not():
    # 7 MB at start, a window filling 300 KB over minutes 1-3, then flat
    filling = _samples(lambda t: 50_000 + (7_000 if t >= 30 else 0) + int(min(300, max(0, t - 60)
                                                                             / 120 * 300)))
    f = soak.figures_of(filling)
    assert f["rss_slope_kb_per_min"] < 10 and abs(f["rss_slope_last_half_kb_per_min"]) < 0.5
    leak = soak.figures_of(_samples(lambda t: 57_000 + int(t / 60 * 35)))  # 35 KB a minute
    assert leak["rss_slope_kb_per_min"] == pytest.approx(35, abs=1)
    assert leak["rss_slope_last_half_kb_per_min"] == pytest.approx(35, abs=1)
    assert leak["cpu_pct"] == pytest.approx(6.0) and leak["cpu_pct_trend_per_min"] == 0
    assert leak["tlog_bytes_per_min"] == pytest.approx(540_000)
    assert (leak["open_files_first"], leak["open_files_last"]) == (3, 33)


def test_it_reads_a_process_of_its_own_kind():
    rss_kb, cpu_s, fds = soak.read_proc(os.getpid())
    assert rss_kb > 10_000 and cpu_s > 0 and fds >= 3
    assert soak.read_proc(2**22 + 12345) is None  # above pid_max: gone


def test_a_short_soak_runs_both_setups_and_reports_each(capsys):
    out = soak.measure(0.4, print, interval_s=4.0)
    setups = out["details"]["soak"]["setups"]
    assert set(setups) == {"embedded", "udp_sim_vehicle", "udp"}
    for name in ("embedded", "udp"):
        f = setups[name]["figures"]
        assert f["exit_status"] == 0, f["log_tail"]
        assert f["samples"] >= 4 and f["rss_kb_last"] > 20_000
        # its link, records and ptys open (the first sample may come after they opened)
        assert f["tlog_bytes_last"] > 0 and f["open_files_last"] > 3
        assert out["figures"][f"soak_{name}_open_files_last"]["median"] == f["open_files_last"]
