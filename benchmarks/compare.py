"""The same 30 Hz rig under each setup, interleaved in rounds, ratios within each round.

Setups (benchmarks.flyer_proc switches):
- baseline: asyncio's standard loop, the link as before issue 13 (pymavlink's pack and
  parse, asyncio's datagram transport) and the fixed 30 Hz tick (`--trigger tick`:
  the tick drains the paddle and head ports and the link each period, as before issue
  22; issue 13's `--wakeups old` is gone with the daemon's code for it);
- uvloop_only: uvloop, the rest as the baseline;
- fastpath_only: asyncio's loop, the rest new (flyer.link.fastpack, frames, batches,
  a step on each input's arrival);
- new: uvloop and the new path (what `flyer run` does by default);
- new_realtime: the same with SCHED_FIFO (`flyer run --realtime`).
Each round runs every setup once, in a rotated order, so a change of load on a shared
machine lands on all of them alike; a ratio is taken within a round, then the median of
the rounds is reported with its spread.
"""

from __future__ import annotations

from typing import Any

from benchmarks.rig import try_twice
from benchmarks.stats import runs
from benchmarks.tick import tick_run

SETUPS: dict[str, tuple[str, ...]] = {
    "baseline": ("--loop", "asyncio", "--codec", "pymavlink", "--trigger", "tick"),
    "uvloop_only": ("--loop", "uvloop", "--codec", "pymavlink", "--trigger", "tick"),
    "fastpath_only": ("--loop", "asyncio", "--codec", "fast"),
    "new": ("--loop", "uvloop", "--codec", "fast"),
    "new_realtime": ("--loop", "uvloop", "--codec", "fast", "--realtime"),
}
# (figure in a run's summary, name in the JSON)
MEASURES = (("cpu_pct", "cpu_30hz_pct"), ("own_work_p99_ms", "own_work_p99_ms"),
            ("own_work_p50_ms", "own_work_p50_ms"), ("jitter_p99_ms", "jitter_p99_30hz_ms"),
            ("tick_to_write_p99_ms", "tick_to_write_p99_ms"),
            ("own_work_decide_p99_ms", "own_work_decide_p99_ms"),
            ("own_work_send_p99_ms", "own_work_send_p99_ms"),
            ("cpu_sys_pct", "cpu_sys_30hz_pct"),
            ("cpu_main_thread_pct", "cpu_main_thread_30hz_pct"),
            ("cpu_records_thread_pct", "cpu_records_thread_30hz_pct"),
            ("wakeups_per_s", "wakeups_per_s"),
            ("paddle_to_setpoint_p50_ms", "paddle_to_setpoint_p50_ms"),
            ("paddle_to_setpoint_p99_ms", "paddle_to_setpoint_p99_ms"))  # fmt: skip
# (ratio name, numerator setup, denominator setup, measure)
RATIOS = (
    ("ratio_cpu_30hz_new_over_baseline", "new", "baseline", "cpu_pct"),
    ("ratio_cpu_30hz_uvloop_only_over_baseline", "uvloop_only", "baseline", "cpu_pct"),
    ("ratio_cpu_30hz_fastpath_only_over_baseline", "fastpath_only", "baseline", "cpu_pct"),
    ("ratio_own_work_p99_new_over_baseline", "new", "baseline", "own_work_p99_ms"),
    ("ratio_own_work_p99_uvloop_only_over_baseline", "uvloop_only", "baseline",
     "own_work_p99_ms"),
    ("ratio_own_work_p99_fastpath_only_over_baseline", "fastpath_only", "baseline",
     "own_work_p99_ms"),
    ("ratio_own_work_p99_new_realtime_over_baseline", "new_realtime", "baseline",
     "own_work_p99_ms"),
    ("ratio_own_work_send_p99_new_over_baseline", "new", "baseline", "own_work_send_p99_ms"),
    ("ratio_wakeups_new_over_baseline", "new", "baseline", "wakeups_per_s"),
    ("ratio_jitter_p99_30hz_realtime_over_without", "new_realtime", "new", "jitter_p99_ms"),
)  # fmt: skip


def measure(rounds: int, windows: int, window_s: float, wait_steer: bool,
            log: Any = None) -> dict[str, Any]:  # fmt: skip
    names = list(SETUPS)
    per_round: list[dict[str, dict[str, Any]]] = []
    realtime: dict[str, Any] = {}
    failures: list[str] = []
    for r in range(rounds):
        order = names[r % len(names):] + names[: r % len(names)]
        got: dict[str, dict[str, Any]] = {}
        for name in order:
            if log is not None:
                log(f"  round {r + 1}/{rounds}: {name}")
            fig = try_twice(lambda n=name: tick_run(30.0, windows, window_s, wait_steer,
                                                   SETUPS[n]),
                            f"round {r + 1} {name}", failures, log)  # fmt: skip
            if fig is None:
                continue
            got[name] = fig
            setup = fig.get("setup") or {}
            if name == "new_realtime":
                realtime = {"granted": setup.get("realtime"),
                            "detail": setup.get("realtime_detail")}  # fmt: skip
        per_round.append(got)

    def value(fig: dict[str, Any] | None, key: str) -> float | None:
        v = fig[key]["median"] if fig is not None else None
        return float(v) if v is not None else None

    figures: dict[str, Any] = {}
    for name in names:
        for key, label in MEASURES:
            figures[f"compare_{name}_{label}"] = runs(
                [value(r.get(name), key) for r in per_round])
    for label, num, den, key in RATIOS:
        ratios = []
        for r in per_round:
            a, b = value(r.get(num), key), value(r.get(den), key)
            ratios.append(a / b if a is not None and b else None)
        figures[label] = runs(ratios, 3)
    granted = 1.0 if realtime.get("granted") else 0.0
    figures["realtime_granted"] = {"median": granted, "min": granted, "max": granted, "runs": 1}
    return {
        "figures": figures,
        "realtime": realtime,
        "setups": {k: " ".join(v) for k, v in SETUPS.items()},
        "rounds": rounds,
        "failures": failures,  # runs that did not start (retried once)
        # what each setup's process said it ran (the last round's)
        "setups_ran": {n: {"setup": f.get("setup")} for n, f in per_round[-1].items()},
        "per_round": [{n: {k: f[k] for k, _l in MEASURES} for n, f in r.items()}
                      for r in per_round],
    }
