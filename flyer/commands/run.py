"""`flyer run --config FILE`: fly, running the daemon until Ctrl-C or --duration."""

from __future__ import annotations

import argparse
import asyncio
import contextlib
import json
import signal
import sys
import threading
from pathlib import Path
from typing import Any

from flyer.commands.common import (
    EXIT_ERROR,
    EXIT_OK,
    EXIT_USAGE,
    duration_problem,
    install_signals,
    load_or_report,
    output_file_problem,
    run_reporting_link_errors,
)


def register(sub: Any) -> None:
    run = sub.add_parser("run", help="fly: run the daemon with a config")
    run.add_argument("--config", required=True, type=Path, help="YAML config file")
    run.add_argument("--duration", type=float, default=None, metavar="SECONDS",
                     help="stop after this many seconds (default: until Ctrl-C)")
    run.add_argument("--summary", type=Path, default=None, metavar="FILE",
                     help="also write the end-of-flight summary as JSON")
    run.add_argument("--json-logs", action="store_true", help="log JSON lines instead of text")
    run.add_argument("--gcs", default=None, metavar="URL",
                     help="forward vehicle telemetry to a GCS, e.g. udpout:127.0.0.1:14550 "
                          "(overrides gcs.link)")  # fmt: skip
    run.add_argument("--view", nargs="?", const="", default=None, metavar="HOST:PORT",
                     help="serve the pilot and operator views (default 127.0.0.1:8080; "
                          "docs/view.md)")  # fmt: skip
    run.add_argument("--loop", choices=("uvloop", "asyncio"), default=None,
                     help="event loop (default: uvloop where installed, else asyncio's)")
    run.add_argument("--realtime", action="store_true",
                     help="ask for SCHED_FIFO real-time scheduling (says once if granted)")
    run.set_defaults(handler=cmd_run)


def cmd_run(args: argparse.Namespace) -> int:
    cfg = load_or_report(args.config)
    if cfg is None:
        return EXIT_USAGE
    if problem := duration_problem("--duration", args.duration):
        print(problem, file=sys.stderr)
        return EXIT_USAGE
    if args.summary is not None and (problem := output_file_problem("--summary", args.summary)):
        print(f"flyer: {problem}", file=sys.stderr)  # before take-off, not after the flight
        return EXIT_USAGE
    if args.gcs is not None:
        from flyer.link.url import parse_link_url

        try:
            gcs_url = parse_link_url(args.gcs, sim=False)
        except ValueError as exc:
            print(f"--gcs: {exc}", file=sys.stderr)
            return EXIT_USAGE
        cfg = cfg.model_copy(update={"gcs": cfg.gcs.model_copy(update={"link": gcs_url})})
    view_at = None
    if args.view is not None:
        from flyer.view.server import parse_view_address

        try:
            view_at = parse_view_address(args.view)
        except ValueError as exc:
            print(f"--view: {exc}", file=sys.stderr)
            return EXIT_USAGE
    from flyer import logs
    from flyer.daemon import Daemon, prepare_process
    from flyer.link.mavlink import LinkError

    logs.configure(cfg.logging.level, args.json_logs or cfg.logging.json_logs)
    import structlog

    from flyer.latency.budget import budget_warnings

    for line in budget_warnings(cfg):
        structlog.get_logger("flyer").warning("radio budget", problem=line)

    from flyer.link.runtime import LoopUnavailable, loop_factory, request_realtime

    try:
        _factory, loop_name = loop_factory(args.loop)
    except LoopUnavailable as exc:
        print(f"--loop: {exc}", file=sys.stderr)
        return EXIT_USAGE
    flog = structlog.get_logger("flyer")
    if args.realtime:  # said once, either way
        rt = request_realtime()
        (flog.info if rt.granted else flog.warning)(
            "real-time scheduling", granted=rt.granted, detail=rt.detail)
    flog.info("event loop", loop=loop_name)
    local_view = view_at is not None and view_at[0] in ("127.0.0.1", "localhost", "::1")
    if local_view and not args.realtime:
        # its browser is on this machine too, and takes the cores from the tick
        flog.info("view on this machine: with its browser here too, --realtime keeps "
                  "the tick on time (docs/view.md)")
    held: list[Any] = []  # --view's port, held from its check to the view's serving
    if view_at is not None:  # before the simulator starts and the flight folder is made
        from flyer.commands.common import reserve_view_port

        held, problem = reserve_view_port(*view_at)
        if problem is not None:
            print(f"flyer: {problem}", file=sys.stderr)
            return EXIT_USAGE
    prepare_process()

    async def main() -> dict[str, Any]:
        stop = asyncio.Event()
        install_signals(stop)
        radios = None
        if cfg.vehicle.link.scheme == "serial" and cfg.vehicle.radio_profile:
            radios = await _read_radios(cfg, stop, flog)
            if stop.is_set():
                return {"stopped_before_start": True}
            if deaf := radios.baud_problem(cfg.vehicle.radio_profile):
                return {"refused": deaf}  # a link known deaf: nothing opened, nothing armed
        daemon = Daemon(cfg, watch_terminal=True,
                        radios_read=radios.reading if radios is not None else None)
        loop = asyncio.get_running_loop()
        loop.add_signal_handler(signal.SIGUSR1, daemon.kill.engage)  # hover now
        loop.add_signal_handler(signal.SIGUSR2, daemon.kill.release)
        if view_at is not None:
            from flyer.view.live import attach_live_view

            attach_live_view(daemon, *view_at).serve_on(held)
        summary = await daemon.run(stop, args.duration)
        if radios is not None:
            summary["radio_settings"] = radios.as_dict()
        _ignore_ctrl_c_from_here(loop)  # landed and closed: exit 0 whatever comes now
        if daemon.view is not None:
            summary["view"] = daemon.view.stats()
        return summary

    errors: tuple[type[Exception], ...] = (LinkError,)
    if view_at is not None:  # aiohttp is imported only for a flight with a view
        from flyer.view.server import ViewError

        errors = (LinkError, ViewError)
    summary = run_reporting_link_errors(main, errors, "flyer", loop=args.loop)
    for sock in held:  # the view's server closed them (closing twice is harmless)
        sock.close()
    if summary is None:
        return EXIT_USAGE
    if "refused" in summary:
        print(f"flyer: {summary['refused']}", file=sys.stderr)
        return EXIT_USAGE
    if summary.get("stopped_before_start"):
        print("flyer: stopped before the flight started (while reading the radios)",
              file=sys.stderr)
        return EXIT_OK
    _print_summary(summary, args.json_logs or cfg.logging.json_logs)
    params_failed = bool(summary.get("vehicle_params", {}).get("failed"))
    if args.summary is not None:
        try:
            args.summary.write_text(json.dumps(summary, indent=2) + "\n")
        except OSError as exc:
            print(f"--summary {args.summary}: cannot write ({exc.strerror})", file=sys.stderr)
            return EXIT_ERROR
    if params_failed:  # vehicle.params did not hold: the user's profile, exit 2
        print("vehicle.params: the profile could not be set (the lines above say why)",
              file=sys.stderr)
        return EXIT_USAGE
    return EXIT_OK


async def _read_radios(cfg: Any, stop: asyncio.Event, flog: Any) -> Any:
    """The SiK radios' settings, read before the link opens (command mode needs the port
    to itself): logged once, with what differs from vehicle.radio_profile. A Ctrl-C here
    stops before anything started."""
    from flyer import sik_params as sp
    from flyer.latency.sik_estimate import StreamSizes, estimate
    from flyer.radio import setup
    from flyer.radio.reading import RadiosSeen

    link = cfg.vehicle.link
    reader = asyncio.ensure_future(setup.read_radios(
        link.device, [link.baud, *setup.USUAL_BAUDS], cfg.vehicle.target_system,
        lambda text: flog.info("radio", detail=text)))
    stopped = asyncio.ensure_future(stop.wait())
    await asyncio.wait({reader, stopped}, return_when=asyncio.FIRST_COMPLETED)
    stopped.cancel()
    if not reader.done():
        reader.cancel()
        with contextlib.suppress(asyncio.CancelledError):
            await reader
        return RadiosSeen(link.device, problem="not read: stopped")
    seen: RadiosSeen = reader.result()
    keys = ("SERIAL_SPEED", "AIR_SPEED", "NETID", "ECC", "MAVLINK", "MAX_WINDOW")
    r = seen.reading
    if r is None:
        flog.warning("radio settings unknown", problem=seen.problem)
        return seen
    model = r.linked_model()
    est = (estimate(model, rate_hz=cfg.vehicle.rate_hz, telemetry_hz=cfg.vehicle.telemetry_hz,
                    gimbal=cfg.feedback.gimbal.enabled, sizes=StreamSizes.measured(),
                    seconds=10) if model is not None else None)  # fmt: skip
    flog.info("radio settings", port=seen.port, firmware=r.local.banner,
              local=sp.describe(r.local.params, keys),
              remote=sp.describe(r.remote.params, keys) if r.remote else "out of reach",
              model_hand_to_vehicle_p50_ms=round(est.up_p50_ms, 1) if est else None,
              model_vehicle_to_platform_p50_ms=round(est.down_p50_ms, 1) if est else None)
    off = {end: d for end, d in seen.differs(cfg.vehicle.radio_profile).items() if d}
    if off or r.remote is None:
        flog.warning("radios do not hold vehicle.radio_profile", differs=off or None,
                     remote="out of reach" if r.remote is None else "read",
                     fix="flyer radio apply --config ...")
    return seen


def _ignore_ctrl_c_from_here(loop: asyncio.AbstractEventLoop) -> None:
    """The stop's path has run (zero setpoints last, records closed): from here to the
    process's end a Ctrl-C changes nothing. During the stop the loop's handler only sets
    the stop again; after it, asyncio's loop puts Python's handler back at its close (a
    Ctrl-C while the summary was written was a KeyboardInterrupt traceback, exit 1) and
    the interpreter's teardown puts a handled SIGINT back to its default action (a Ctrl-C
    there ended the process by the signal, 130 in a shell). An ignored SIGINT stays
    ignored through both (CPython's _PySignal_Fini). Blocked while it is switched, so one
    arriving in between is dropped, not raised."""
    if threading.current_thread() is not threading.main_thread():
        return  # signals are the main thread's (a test may run this elsewhere)
    signal.pthread_sigmask(signal.SIG_BLOCK, {signal.SIGINT})
    try:
        loop.remove_signal_handler(signal.SIGINT)
        signal.signal(signal.SIGINT, signal.SIG_IGN)
    finally:
        signal.pthread_sigmask(signal.SIG_UNBLOCK, {signal.SIGINT})


SUMMARY_LINE_KEYS = ("duration_s", "commands_sent", "command_rate_hz", "command_rate_steering_hz",
                     "telemetry_messages", "distance_flown_m", "min_altitude_m",
                     "max_altitude_m", "controller_mode", "rtt_ms", "loss_pct", "command_age_ms",
                     "hand_to_vehicle_ms", "vehicle_to_platform_ms")


def _print_summary(summary: dict[str, Any], json_logs: bool) -> None:
    """The closing line: text, or with JSON logs one more JSON line like the others."""
    shown = {k: summary.get(k) for k in SUMMARY_LINE_KEYS
             if k in summary or k != "command_rate_steering_hz"}
    if json_logs:
        import structlog

        structlog.get_logger("flyer").info("flight summary", **shown)
        return
    print("flight summary: " + ", ".join(f"{k}={v}" for k, v in shown.items()), file=sys.stderr)
