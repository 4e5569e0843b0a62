"""Where the CPU at 30 Hz goes, by stage, for the baseline and the new path (same run).

`benchmarks.flyer_proc --cpu-split` charges the main thread's CPU clock to what it runs:
the telemetry (the vehicle's datagrams and all they feed: the session's gates, the loss
and latency monitor, the tlog's appends), the device reads (paddles, head), the
platform's frame (its own timer on the baseline, in the tick on the new path), each
wherever it runs (its own wake-up on the baseline, inside the tick on the new path), the
rest of the tick (the pure tick, setpoint, gimbal, records' appends) and the rest (the loop
itself, the deadline's wake-ups, the 1-4 Hz timers); the records' writer thread is its
own clock. The setups alternate, `rounds` times each; figures are % of a core, medians.
The split's own clock reads cost about 0.1 % of a core.

What it answers (issue 13): what the new path would cost against the baseline if its
event loop were free. `ratio_cpu_30hz_new_if_loop_free_over_baseline` is the new path's
process CPU without its "rest" stage (the loop, its wake-ups and timers: what uvloop and
the fewer wake-ups act on) over the baseline's process CPU, round by round. What it
keeps is work per message and per tick, most of it code both setups share (the session's
handler, the device decoders, the pure tick, the writes): no switch of the bench
removes it.
"""

from __future__ import annotations

from typing import Any

from benchmarks.compare import SETUPS
from benchmarks.rig import run_flyer
from benchmarks.stats import runs

SPLIT_SETUPS = ("baseline", "new")
STAGES = ("telemetry", "device_reads", "feedback", "tick", "rest")


def _percentages(out: dict[str, Any]) -> dict[str, float]:
    (w,) = out["windows"]
    wall_s = w["wall_s"]
    split = out["cpu_split"] or {}
    inner = {k: split.get(f"of_tick_{k}_s", 0.0) for k in STAGES}  # the tick's own reads
    cpu_s = {k: split.get(f"{k}_s", 0.0) + inner[k] for k in STAGES}
    cpu_s["tick"] = split.get("tick_s", 0.0) - sum(inner.values())  # the rest of the tick
    pct = {f"{k}_pct": 100.0 * v / wall_s for k, v in cpu_s.items()}
    pct["process_pct"] = 100.0 * w["cpu_s"] / wall_s
    pct["main_thread_pct"] = 100.0 * split.get("main_thread_s", 0.0) / wall_s
    threads = w.get("thread_cpu_s") or {}
    pct["records_thread_pct"] = 100.0 * threads.get("flyer-records", 0.0) / wall_s
    pct["context_switches_per_s"] = w.get("context_switches", 0) / wall_s
    return pct


def measure(rounds: int, window_s: float, log: Any = None) -> dict[str, Any]:
    got: dict[str, list[dict[str, float]]] = {n: [] for n in SPLIT_SETUPS}
    failures: list[str] = []
    for r in range(rounds):
        for name in SPLIT_SETUPS if r % 2 == 0 else reversed(SPLIT_SETUPS):
            if log is not None:
                log(f"  cpu split {r + 1}/{rounds}: {name}")
            try:
                out = run_flyer(30.0, 1, window_s, extra_args=[*SETUPS[name], "--cpu-split"])
                got[name].append(_percentages(out))
            except (RuntimeError, KeyError, ValueError) as exc:
                failures.append(f"round {r + 1} {name}: {exc}")
    figures: dict[str, Any] = {}
    for name, rows in got.items():
        for key in (rows[0] if rows else {}):
            figures[f"cpu_split_{name}_{key}"] = runs([row[key] for row in rows])
    ratios = [(new["process_pct"] - new["rest_pct"]) / base["process_pct"]
              for base, new in zip(got["baseline"], got["new"], strict=False)
              if base["process_pct"] > 0]  # fmt: skip
    figures["ratio_cpu_30hz_new_if_loop_free_over_baseline"] = runs(ratios, 3)
    return {"figures": figures, "failures": failures, "rounds": rounds, "window_s": window_s}
