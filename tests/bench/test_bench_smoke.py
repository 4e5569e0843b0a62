"""The benchmark runner, at tiny sizes, so it cannot rot: every figure is there, as a number.

Nothing about time is asserted: timings belong to `make bench` (docs/performance.md).
"""

import json
import math
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]

FIGURES = [
    *(f"tick_{r}hz_{k}" for r in (30, 250) for k in (
        "jitter_p50_ms", "jitter_p99_ms", "jitter_max_ms", "drift_commands",
        "timing_drift_ms_per_60s")),
    "cpu_30hz_pct", "cpu_250hz_pct",
    "compute_own_work_p50_ms", "compute_own_work_p99_ms", "compute_tick_to_write_p99_ms",
    "compute_tick_work_p99_ms", "compute_command_age_p50_ms", "compute_command_age_p99_ms",
    "headroom_max_rate_hz",
    *(f"rtt_{path}_{pace}_{s}" for path in ("floor", "flyer", "flyer_baseline", "mavproxy")
      for pace in ("b2b", "30hz") for s in ("median_us", "p99_us")),
    *(f"ratio_{r}_{pace}_{s}" for r in ("flyer_over_floor", "flyer_baseline_over_floor",
                                        "mavproxy_over_flyer")
      for pace in ("b2b", "30hz") for s in ("median", "p99")),
    # issue 13: the baseline (asyncio + pymavlink's pack) against the new path, one run
    *(f"compare_{setup}_{m}" for setup in ("baseline", "uvloop_only", "fastpath_only", "new",
                                           "new_realtime")
      for m in ("cpu_30hz_pct", "own_work_p99_ms", "own_work_p50_ms", "jitter_p99_30hz_ms",
                "tick_to_write_p99_ms")),
    *(f"ratio_{m}_{setup}_over_baseline" for m in ("cpu_30hz", "own_work_p99")
      for setup in ("new", "uvloop_only", "fastpath_only")),
    "ratio_jitter_p99_30hz_realtime_over_without", "realtime_granted",
    # where the CPU goes, by stage (benchmarks.cpu_split)
    *(f"cpu_split_{setup}_{k}_pct" for setup in ("baseline", "new") for k in (
        "process", "main_thread", "records_thread", "telemetry", "device_reads", "feedback",
        "tick", "rest")),
    "ratio_cpu_30hz_new_if_loop_free_over_baseline",
    "codec_encode_flyer_msgs_per_s", "codec_encode_pymavlink_msgs_per_s",
    "codec_decode_flyer_msgs_per_s", "codec_decode_pymavlink_msgs_per_s",
    "ratio_codec_encode_flyer_over_pymavlink", "ratio_codec_decode_flyer_over_pymavlink",
    "codec_encode_flyer_baseline_msgs_per_s", "codec_decode_flyer_read_msgs_per_s",
    "codec_decode_flyer_baseline_msgs_per_s", "ratio_codec_decode_flyer_read_over_pymavlink",
]


def _number(x) -> bool:
    return isinstance(x, int | float) and not isinstance(x, bool) and math.isfinite(x)


def test_bench_smoke_writes_every_figure(tmp_path):
    out = tmp_path / "bench.json"
    proc = subprocess.run(
        [sys.executable, "-m", "benchmarks", "--smoke", "--out", str(out)],
        cwd=ROOT, capture_output=True, text=True, timeout=300,
    )
    assert proc.returncode == 0, proc.stderr[-2000:]
    result = json.loads(out.read_text())
    for key in ("cores", "python", "cpu_model"):
        assert result["machine"][key], key
    mavproxy_ok = result["mavproxy"]["available"]
    if not mavproxy_ok:  # said why, in the JSON and on the terminal
        assert result["mavproxy"]["reason"]
        assert "MAVProxy: unavailable" in proc.stdout
    figures = result["figures"]
    missing = [k for k in FIGURES if k not in figures]
    assert not missing, missing
    for key in FIGURES:
        fig = figures[key]
        if "mavproxy" in key and not mavproxy_ok:
            assert fig["median"] is None, key
            continue
        assert _number(fig["median"]), (key, fig)
        assert _number(fig["min"]) and _number(fig["max"]), (key, fig)
        assert fig["min"] <= fig["median"] <= fig["max"], (key, fig)
        assert fig["runs"] >= 1, key
    # the pieces really ran: setpoints were counted, messages decoded, ratios are ratios
    assert result["details"]["tick_30hz"]["drift"]["commands"] > 0
    assert result["details"]["tick_30hz"]["ticks"] > 0
    assert figures["codec_decode_flyer_msgs_per_s"]["median"] > 0
    assert result["details"]["roundtrip"]["lost"]["flyer"] == 0
    assert result["details"]["roundtrip"]["lost"]["flyer_baseline"] == 0
    # the split charged the main thread's CPU to its stages: the tick and telemetry ran
    for setup in ("baseline", "new"):
        assert figures[f"cpu_split_{setup}_tick_pct"]["median"] > 0, setup
        assert figures[f"cpu_split_{setup}_telemetry_pct"]["median"] > 0, setup
    assert not result["details"]["cpu_split"]["failures"]
    # each setup of the comparison really ran as asked (its process says how it ran)
    ran = result["details"]["compare"]["setups_ran"]
    setups = {name: fig["setup"] for name, fig in ran.items()}
    assert setups["baseline"]["loop"] == "asyncio" and setups["baseline"]["codec"] == "pymavlink"
    assert setups["baseline"]["wakeups"] == "old" and setups["baseline"]["deadline"] == "two-stage"
    assert setups["new"]["wakeups"] == "new"
    assert setups["new"]["loop"] == "uvloop" and setups["new"]["codec"] == "fast"
    assert setups["uvloop_only"]["loop"] == "uvloop"
    assert setups["fastpath_only"]["codec"] == "fast"
    assert setups["new_realtime"]["realtime_detail"] != "not asked"
    for key in ("ratio_cpu_30hz_new_over_baseline", "ratio_own_work_p99_new_over_baseline"):
        assert key in result["targets"] and key in proc.stdout
    for key in ("tick_30hz_jitter_p99_ms", "compute_own_work_p99_ms", "cpu_30hz_pct"):
        assert key in result["targets"] and result["targets"][key]["target"]
        assert key in proc.stdout  # the table on the terminal
