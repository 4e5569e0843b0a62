"""Command line: `flyer run`, `flyer check-config`, `flyer sim-vehicle`.

A user's mistake (bad config, unreachable port) gets a clear line and exit status 2,
never a traceback.
"""

from __future__ import annotations

import argparse
import asyncio
import json
import signal
import sys
from collections.abc import Callable, Coroutine
from pathlib import Path
from typing import Any

from flyer import __version__
from flyer.config import Config, ConfigError, load_config

EXIT_OK, EXIT_ERROR, EXIT_USAGE = 0, 1, 2


def _parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(
        prog="flyer",
        description="Ground station for embodied drone flight: fly a quadcopter like a bird.",
    )
    p.add_argument("--version", action="version", version=f"flyer {__version__}")
    sub = p.add_subparsers(dest="command", required=True, metavar="COMMAND")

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

    check = sub.add_parser("check-config", help="validate a config file and exit")
    check.add_argument("file", type=Path)

    simv = sub.add_parser("sim-vehicle", help="run the simulated vehicle on its own")
    simv.add_argument("--link", default="tcpin:127.0.0.1:5760",
                      help="where it listens or sends (default tcpin:127.0.0.1:5760, like SITL)")
    simv.add_argument("--config", type=Path, default=None, help="config whose sim: section to use")
    simv.add_argument("--duration", type=float, default=None, metavar="SECONDS")
    simv.add_argument("--param", action="append", default=[], metavar="NAME=VALUE",
                      help="an ArduCopter parameter's value at power-up (repeatable; "
                           "over the config's sim.params)")
    simv.add_argument("--json-logs", action="store_true")

    import importlib

    from flyer.commands import MODULES

    for name in MODULES:
        importlib.import_module(f"flyer.commands.{name}").register(sub)
    return p


def load_or_report(path: Path) -> Config | None:
    """The config, or None after printing each problem on its own line to stderr."""
    return _load(path)


def _load(path: Path) -> Config | None:
    try:
        return load_config(path)
    except ConfigError as exc:
        for line in exc.problems:
            print(f"{path}: {line}" if not line.startswith(str(path)) else line, file=sys.stderr)
        return None


def install_signals(stop: asyncio.Event) -> None:
    loop = asyncio.get_running_loop()
    for sig in (signal.SIGINT, signal.SIGTERM):
        loop.add_signal_handler(sig, stop.set)


def cmd_check_config(args: argparse.Namespace) -> int:
    cfg = _load(args.file)
    if cfg is None:
        return EXIT_USAGE
    v, c = cfg.vehicle, cfg.controller
    print(f"{args.file}: OK (link {v.link}, {v.autopilot}, {v.rate_hz:g} Hz, "
          f"controller {c.mode}, floor {cfg.safety.floor_m:g} m)")
    from flyer.link.budget import budget_warnings

    # valid, but would overflow a radio: said, not refused (the radio may not be stock)
    for line in budget_warnings(cfg):
        print(f"warning: {line}", file=sys.stderr)
    return EXIT_OK


def cmd_run(args: argparse.Namespace) -> int:
    cfg = _load(args.config)
    if cfg is None:
        return EXIT_USAGE
    if args.duration is not None and not args.duration > 0:
        print(f"--duration: must be a positive number of seconds, got {args.duration}",
              file=sys.stderr)
        return EXIT_USAGE
    if args.gcs is not None:
        from flyer.link.url import parse_link_url

        try:
            gcs_url = parse_link_url(args.gcs)
        except ValueError as exc:
            print(f"--gcs: {exc}", file=sys.stderr)
            return EXIT_USAGE
        cfg = cfg.model_copy(update={"gcs": cfg.gcs.model_copy(update={"link": gcs_url})})
    from flyer import logs
    from flyer.daemon import Daemon, freeze_startup_objects
    from flyer.link.mavlink import LinkError

    logs.configure(cfg.logging.level, args.json_logs or cfg.logging.json_logs)
    import structlog

    from flyer.link.budget import budget_warnings

    for line in budget_warnings(cfg):
        structlog.get_logger("flyer").warning("radio budget", problem=line)

    freeze_startup_objects()

    async def main() -> dict[str, Any]:
        stop = asyncio.Event()
        install_signals(stop)
        daemon = Daemon(cfg, watch_terminal=True)
        loop = asyncio.get_running_loop()
        loop.add_signal_handler(signal.SIGUSR1, daemon.engage_kill)  # hover now
        loop.add_signal_handler(signal.SIGUSR2, daemon.release_kill)
        return await daemon.run(stop, args.duration)

    summary = run_reporting_link_errors(main, LinkError, "flyer")
    if summary is None:
        return EXIT_USAGE
    _print_summary(summary)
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


def _print_summary(summary: dict[str, Any]) -> None:
    keys = ("duration_s", "commands_sent", "command_rate_hz", "telemetry_messages",
            "distance_flown_m", "min_altitude_m", "max_altitude_m", "controller_mode", "rtt_ms",
            "loss_pct", "command_age_ms")
    print("flight summary: " + ", ".join(f"{k}={summary.get(k)}" for k in keys), file=sys.stderr)


def cmd_sim_vehicle(args: argparse.Namespace) -> int:
    from flyer import logs
    from flyer.link.mavlink import LinkError
    from flyer.link.url import parse_link_url
    from flyer.sim.vehicle import serve_sim_vehicle

    cfg = _load(args.config) if args.config else Config()
    if cfg is None:
        return EXIT_USAGE
    try:
        url = parse_link_url(args.link)
    except ValueError as exc:
        print(f"--link: {exc}", file=sys.stderr)
        return EXIT_USAGE
    from flyer.sim.params import parse_param_assignment

    params: dict[str, float] = {}
    for text in args.param:
        try:
            name, value = parse_param_assignment(text)
        except ValueError as exc:
            print(f"--param: {exc}", file=sys.stderr)
            return EXIT_USAGE
        params[name] = value
    logs.configure(cfg.logging.level, args.json_logs)

    async def main() -> None:
        stop = asyncio.Event()
        install_signals(stop)
        if args.duration:
            asyncio.get_running_loop().call_later(args.duration, stop.set)
        await serve_sim_vehicle(cfg.sim, url, stop=stop, params=params)

    if run_reporting_link_errors(main, LinkError, "flyer sim-vehicle") is None:
        return EXIT_USAGE
    return EXIT_OK


def run_reporting_link_errors(
    main: Callable[[], Coroutine[Any, Any, Any]], error: type[Exception], prog: str
) -> Any:
    """asyncio.run(main()); a link that cannot open becomes one line (returns None)."""
    failed: list[BaseException] = []
    result: Any = None
    try:
        result = asyncio.run(main())
    except* error as group:
        failed.extend(group.exceptions)
    for exc in failed:
        print(f"{prog}: {exc}", file=sys.stderr)
    if failed:
        return None
    return True if result is None else result


def main(argv: list[str] | None = None) -> int:
    args = _parser().parse_args(argv)
    handlers = {"run": cmd_run, "check-config": cmd_check_config, "sim-vehicle": cmd_sim_vehicle}
    handler = getattr(args, "handler", None) or handlers[args.command]
    try:
        return int(handler(args))
    except KeyboardInterrupt:
        return EXIT_OK
