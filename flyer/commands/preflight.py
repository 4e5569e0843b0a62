"""`flyer preflight --config FILE [--json OUT] [--apply-params]`: the field day's checklist.

Connects exactly as `flyer run` would, steers nothing, changes nothing on the vehicle
(unless --apply-params sets the parameter profile), and prints one line per check,
PASS / WARN / FAIL with the reason, then a verdict. Exit 0: all pass; 1: warnings;
2: a failure, a config error, Ctrl-C before the verdict (INTERRUPTED: nothing verified)
or an unexpected error (one line, no verdict). A Ctrl-C after the verdict changes
nothing: the exit status is the verdict's. Progress goes to stderr while it waits.
"""

from __future__ import annotations

import argparse
import asyncio
import json
import signal
import sys
import threading
import time
from pathlib import Path
from typing import Any

from flyer.commands.common import EXIT_USAGE, load_or_report

INTERRUPTED = "INTERRUPTED: nothing verified (preflight stopped before its verdict)"


def _one_line(exc: BaseException) -> str:
    """The innermost error of a TaskGroup's nesting, as `Type: message` on one line."""
    while isinstance(exc, BaseExceptionGroup) and exc.exceptions:
        exc = exc.exceptions[0]
    text = " ".join(str(exc).split())
    return f"{type(exc).__name__}: {text}" if text else type(exc).__name__


def _verdict_given() -> None:
    """From the verdict to the process's end a Ctrl-C changes nothing: the exit status is
    the verdict's. SIGINT is ignored, not handled: the interpreter's teardown (~0.1 s after
    the verdict here) puts a handled SIGINT back to its default action, and a Ctrl-C then
    ended the process by the signal (exit -2, 130 in a shell) whatever the verdict; an
    ignored one it leaves ignored (CPython's _PySignal_Fini). A Ctrl-C already pending is
    raised here, before the verdict: INTERRUPTED."""
    if threading.current_thread() is threading.main_thread():
        signal.signal(signal.SIGINT, signal.SIG_IGN)


def register(sub: Any) -> None:
    pf = sub.add_parser("preflight", help="check vehicle, link, signing, failsafes and devices "
                                          "before a flight: PASS / WARN / FAIL")
    pf.add_argument("--config", required=True, type=Path, help="YAML config file (as for run)")
    pf.add_argument("--json", type=Path, default=None, metavar="FILE",
                    help="also write every check as JSON")
    pf.add_argument("--apply-params", action="store_true",
                    help="set the parameter profile (vehicle.params) and verify it")
    pf.add_argument("--wait-s", type=float, default=10.0, metavar="SECONDS",
                    help="how long to wait for the vehicle's heartbeat and ready estimator "
                         "(default 10)")
    pf.add_argument("--devices-s", type=float, default=6.0, metavar="SECONDS",
                    help="how long to watch the devices (paddles: move them meanwhile; "
                         "default 6)")
    pf.set_defaults(handler=cmd_preflight)


def cmd_preflight(args: argparse.Namespace) -> int:
    try:
        return _preflight(args)
    except KeyboardInterrupt:  # Ctrl-C before the verdict (loading, the checks' lines)
        print(INTERRUPTED)
        return EXIT_USAGE


def _preflight(args: argparse.Namespace) -> int:
    cfg = load_or_report(args.config)
    if cfg is None:
        return EXIT_USAGE
    for name, value in (("--wait-s", args.wait_s), ("--devices-s", args.devices_s)):
        if not 0 < value <= 600:
            print(f"{name}: must be a positive number of seconds up to 600, got {value:g}",
                  file=sys.stderr)
            return EXIT_USAGE
    from flyer import logs
    from flyer.preflight.checks import run_checks
    from flyer.preflight.observe import observe
    from flyer.preflight.result import exit_status, verdict_line

    logs.configure("error", False)  # the checklist is the output; the logs would repeat it
    start_s = time.monotonic()

    def say(text: str) -> None:
        print(f"  [{time.monotonic() - start_s:4.1f} s] {text}", file=sys.stderr, flush=True)

    say(f"preflight of {args.config}: a few seconds")
    try:
        # Ctrl-C: asyncio.run cancels observe(), which raises it, and asyncio.run turns
        # that into KeyboardInterrupt
        obs = asyncio.run(observe(cfg, say, wait_s=args.wait_s, devices_s=args.devices_s,
                                  apply_params=args.apply_params))  # fmt: skip
        checks = run_checks(cfg, obs)
    except KeyboardInterrupt:  # Ctrl-C: no verdict is a failure, never READY (exit 0)
        print(INTERRUPTED)
        return EXIT_USAGE
    except Exception as exc:  # a defect of ours: one line, and never a verdict
        print(f"FAILED: preflight stopped on an unexpected error ({_one_line(exc)}): nothing "
              "verified; please report it")
        return EXIT_USAGE
    width = max(len(c.name) for c in checks)
    for c in checks:
        print(f"{c.status:4}  {c.name:<{width}}  {c.reason}")
        for note in c.notes:
            print(f"      {'':<{width}}  - {note}")
    verdict = verdict_line(checks)
    status = exit_status(checks)
    _verdict_given()
    print(verdict)
    print("not checked by flyer: propellers (tight, right way round, undamaged), battery "
          "connectors and straps, airspace and permissions, weather (docs/safety.md)")
    if args.json is not None:
        doc = {"config": str(args.config), "verdict": verdict, "exit_status": status,
               "duration_s": round(time.monotonic() - start_s, 2),
               "checks": [c.as_dict() for c in checks]}  # fmt: skip
        try:
            args.json.write_text(json.dumps(doc, indent=2, default=str) + "\n")
        except OSError as exc:
            print(f"--json {args.json}: cannot write ({exc.strerror})", file=sys.stderr)
            return EXIT_USAGE
    return status
