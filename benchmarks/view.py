"""The view's cost to the tick: three open pages against none, in the same run.

Conditions, interleaved run by run so that the machine's drift falls on all alike:
- `none`: flyer with its view served and no page open;
- `ws3`: three WebSocket clients reading every frame (flyer's own cost of serving);
- `pages3`: three real pages in Debian's headless chromium (pilot, operator, pilot) on
  the same machine, rendering with SwiftShader: the browser's load on the 2 cores is in;
- `pages3_niced`: the same browser started with `nice 19`, as docs/view.md advises for a
  rig whose one laptop runs flyer and the screen's browser;
- `none_rt` and `pages3_rt`: `none` and `pages3` with flyer under `--realtime`
  (SCHED_FIFO; the browser at the normal policy), the rig's other answer: the kernel
  gives the tick its core the moment it wakes, whatever the browser is drawing.

Every condition runs the fixed tick (`--trigger tick`, benchmarks.tick.FIXED_TICK): its
jitter is what a view could disturb, and on arrival there is no fixed deadline to be
late for (the 07:14 run of 2026-12-22 ran the view on arrival and got no jitter at all).
What three pages cost the latencies from arrival is not measured yet.

Figures: the tick's jitter p99 per condition (median over runs of each run's p99 over
all its ticks),
the ratios against `none` (target: at most 1.10), the setpoints' drift (none lost: the
count over whole seconds equals rate x seconds) and the frames the pages got and dropped.
"""

from __future__ import annotations

import importlib.util
import shutil
from typing import Any

from benchmarks.rig import RUN_FAILED, run_flyer
from benchmarks.stats import pct, runs
from benchmarks.tick import FIXED_TICK, summarise

RATIO_LIMIT = 1.10


def _one(kind: str, clients: int, nice: int, realtime: bool, windows: int, window_s: float,
         wait_steer: bool) -> dict[str, Any]:  # fmt: skip
    extra = [*FIXED_TICK, "--view-clients", str(clients), "--view-kind", kind,
             "--view-nice", str(nice)]
    if realtime:
        extra.append("--realtime")
    out = run_flyer(30.0, windows, window_s, wait_steer=wait_steer, extra_args=extra)
    fig = summarise(out)
    # p99 over every tick of the run (a few hundred), not per 5 s window (its 2nd largest)
    lateness = [x for w in out.get("windows") or [] for x in w["lateness_s"]]
    fig["pooled_p99_ms"] = pct(lateness, 99) * 1e3 if lateness else None
    fig["view"] = out.get("view")
    fig["view_clients"] = out.get("view_clients")
    fig["view_overlap"] = out.get("view_overlap")
    fig["realtime"] = (out.get("setup") or {}).get("realtime")
    return fig


def browser_unavailable() -> str | None:
    """Why the real pages cannot run here (the pages' process needs Debian's chromium and
    playwright to drive it), or None."""
    if shutil.which("chromium") is None:
        return "no chromium on PATH (Debian: apt-get install chromium)"
    if importlib.util.find_spec("playwright") is None:
        return "playwright is not installed in this venv (pip install -e '.[test]')"
    return None


BROWSER_CONDITIONS = ("pages3", "pages3_niced", "none_rt", "pages3_rt")


def measure(rounds: int, windows: int, window_s: float, wait_steer: bool,
            browser: bool, log: Any) -> dict[str, Any]:  # fmt: skip
    """The figures of every condition that ran. The browser's conditions are skipped, and
    said so (`details.browser_skipped`), where the browser cannot run; the rest goes on."""
    # (name, client kind, clients, the browser's nice, flyer --realtime, the condition
    # its ratio is taken against)
    conditions = [("none", "ws", 0, 0, False, ""), ("ws3", "ws", 3, 0, False, "none")]
    skipped = browser_unavailable() if browser else None  # None: ran, or not asked
    if skipped is None:
        conditions += [("pages3", "chromium", 3, 0, False, "none"),
                       ("pages3_niced", "chromium", 3, 19, False, "none"),
                       ("none_rt", "ws", 0, 0, True, ""),
                       ("pages3_rt", "chromium", 3, 0, True, "none_rt")]  # fmt: skip
    elif browser:
        log(f"view: the browser's conditions are skipped: {skipped}")
    per: dict[str, list[dict[str, Any]]] = {c[0]: [] for c in conditions}
    against = {c[0]: c[5] for c in conditions}
    for r in range(rounds):
        for name, kind, n, nice, rt, _against in conditions:
            if name not in per:  # dropped in an earlier round
                continue
            log(f"view: {name}, round {r + 1}/{rounds} ...")
            try:
                per[name].append(_one(kind, n, nice, rt, windows, window_s, wait_steer))
            except RUN_FAILED as exc:
                if kind != "chromium":
                    raise  # flyer itself did not run: the part fails, run.py says so
                # the pages did not start (a browser that cannot run here): the browser's
                # conditions go, the rest of the view's figures stay
                skipped = f"the pages did not start ({exc})"
                log(f"view: the browser's conditions are skipped: {skipped}")
                for gone in BROWSER_CONDITIONS:
                    per.pop(gone, None)
    figures: dict[str, Any] = {}
    details: dict[str, Any] = {"conditions": list(per), "browser": "pages3" in per,
                               "browser_skipped": None if "pages3" in per else skipped,
                               "realtime_granted": [f.get("realtime") for f in
                                                    per.get("none_rt", [])]}  # fmt: skip
    for name, figs in per.items():
        vals = [f["pooled_p99_ms"] for f in figs]
        figures[f"view_{name}_jitter_p99_ms"] = runs(vals)
        figures[f"view_{name}_drift_commands"] = runs(
            [abs(f["drift"]["drift_commands"]) for f in figs])
        details[name] = [{
            "jitter_p99_ms": f["pooled_p99_ms"], "drift": f["drift"], "overruns": f["overruns"],
            "cpu_pct": f["cpu_pct"], "view": f["view"], "view_clients": f["view_clients"],
            "view_overlap": f["view_overlap"],
        } for f in figs]  # fmt: skip
        if against[name]:
            sent = [sum(f["view_clients"]["frames"]) for f in figs if f["view_clients"]]
            figures[f"view_{name}_frames_received"] = runs(sent)
            dropped = [f["view"]["frames_dropped"] for f in figs if f["view"]]
            figures[f"view_{name}_frames_dropped"] = runs(dropped)
            work = [(f["view"].get("push_work_ms") or {}).get("p99") for f in figs if f["view"]]
            figures[f"view_{name}_push_work_p99_ms"] = runs(work)
            # flyer's own share: ticks the push could have delayed (it held the loop then)
            hit = [f["view_overlap"]["delayed_by_push"] for f in figs if f["view_overlap"]]
            figures[f"view_{name}_ticks_delayed_by_push"] = runs(hit)
    for name in per:  # paired by round: each ratio from runs next to each other
        base = against[name]
        if not base:
            continue
        ratios = [a["pooled_p99_ms"] / b["pooled_p99_ms"]
                  for a, b in zip(per[name], per[base], strict=True)
                  if a["pooled_p99_ms"] and b["pooled_p99_ms"]]
        figures[f"ratio_view_{name}_over_{base}_p99"] = runs(ratios)
    return {"figures": figures, "details": details}
