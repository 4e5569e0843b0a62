"""`flyer sim-vehicle`: the simulated vehicle on its own, listening like SITL."""

from __future__ import annotations

import argparse
import asyncio
import sys
from pathlib import Path
from typing import Any

from flyer.commands.common import (
    EXIT_OK,
    EXIT_USAGE,
    duration_problem,
    install_signals,
    load_or_report,
    output_file_problem,
    run_reporting_link_errors,
)
from flyer.config import Config


def register(sub: Any) -> None:
    simv = sub.add_parser("sim-vehicle", help="run the simulated vehicle on its own")
    simv.add_argument("--link", default="tcpin:127.0.0.1:5760",
                      help="where it listens or sends (default tcpin:127.0.0.1:5760, like SITL)")
    simv.add_argument("--config", type=Path, default=None, help="config whose sim: section to use")
    simv.add_argument("--duration", type=float, default=None, metavar="SECONDS",
                      help="stop after this many seconds (default: until Ctrl-C)")
    simv.add_argument("--param", action="append", default=[], metavar="NAME=VALUE",
                      help="a parameter's value at power-up, by the autopilot's name (repeatable; "
                           "over the config's sim.params)")
    simv.add_argument("--autopilot", choices=("arducopter", "px4"), default=None,
                      help="whose personality (default: the config's sim.autopilot, "
                           "arducopter): px4 speaks PX4's modes, OFFBOARD and parameters")
    simv.add_argument("--sik-radio", type=Path, default=None, metavar="PATH",
                      help="put an emulated SiK radio pair in front of the vehicle: the ground "
                           "radio is a pseudo-terminal, linked at PATH (open it as "
                           "serial:PATH:57600); PATH must be free or a stale link of an "
                           "earlier run; --link is then ignored (docs/radio.md)")
    simv.add_argument("--sik-flash", type=Path, default=None, metavar="FILE",
                      help="with --sik-radio: keep both radios' saved settings in FILE (JSON), "
                           "as a real radio keeps them over a power cycle")
    simv.add_argument("--sik-firmware", choices=("2.2", "1.9"), default=None,
                      help="with --sik-radio: which firmware they run (default 2.2; 1.9 prints "
                           "ATI5 as 'S1: SERIAL_SPEED=57', 2.2 as 'S1:SERIAL_SPEED=57')")
    simv.add_argument("--safety-pilot", action="store_true",
                      help="a scripted safety pilot, once a ground station heartbeats: PX4 "
                           "arms, takes off and switches to Offboard once flyer streams; "
                           "ArduCopter goes to GUIDED, arms and takes off (sim.safety_pilot; "
                           "docs/simulation.md)")
    simv.add_argument("--loop", choices=("uvloop", "asyncio"), default=None,
                      help="event loop (default: uvloop where installed, else asyncio's)")
    simv.add_argument("--json-logs", action="store_true", help="log JSON lines instead of text")
    simv.set_defaults(handler=cmd_sim_vehicle)


def cmd_sim_vehicle(args: argparse.Namespace) -> int:
    from flyer import logs
    from flyer.link.mavlink import LinkError
    from flyer.link.url import parse_link_url
    from flyer.sim.autopilots import parse_sim_param, serve_sim_vehicle

    if problem := duration_problem("--duration", args.duration) or _radio_problem(args):
        print(f"flyer sim-vehicle: {problem}", file=sys.stderr)
        return EXIT_USAGE
    cfg = load_or_report(args.config) if args.config else Config()
    if cfg is None:
        return EXIT_USAGE
    try:
        url = parse_link_url(args.link)
    except ValueError as exc:
        print(f"--link: {exc}", file=sys.stderr)
        return EXIT_USAGE
    if url.scheme == "sim":
        print(f"--link: {SIM_IS_NO_ADDRESS}", file=sys.stderr)
        return EXIT_USAGE
    if args.autopilot is not None and args.autopilot != cfg.sim.autopilot:
        if cfg.sim.params:
            print(f"--autopilot {args.autopilot}: the config's sim.params name "
                  f"{cfg.sim.autopilot}'s parameters ({', '.join(cfg.sim.params)}); use a "
                  f"config without them, or --param", file=sys.stderr)
            return EXIT_USAGE
        cfg = cfg.model_copy(update={"sim": cfg.sim.model_copy(
            update={"autopilot": args.autopilot})})
    if args.safety_pilot:
        cfg = cfg.model_copy(update={"sim": cfg.sim.model_copy(update={
            "safety_pilot": cfg.sim.safety_pilot.model_copy(update={"enabled": True})})})
    params: dict[str, float] = {}
    for text in args.param:
        try:
            name, value = parse_sim_param(cfg.sim.autopilot, text)
        except ValueError as exc:
            print(f"--param: {exc}", file=sys.stderr)
            return EXIT_USAGE
        params[name] = value
    logs.configure(cfg.logging.level, args.json_logs)

    async def main() -> None:
        stop = asyncio.Event()
        install_signals(stop)
        if args.duration is not None:
            asyncio.get_running_loop().call_later(args.duration, stop.set)
        if args.sik_radio is None:
            await serve_sim_vehicle(cfg.sim, url, stop=stop, params=params)
        else:
            await _serve_behind_sik(cfg, args, stop, params)

    from flyer.latency.sik_pty import LinkPathError

    errors = (LinkError, LinkPathError)  # the latter: PATH taken between the check and the link
    if run_reporting_link_errors(main, errors, "flyer sim-vehicle", args.loop) is None:
        return EXIT_USAGE
    return EXIT_OK


SIM_IS_NO_ADDRESS = ("'sim' is flyer's embedded simulated vehicle, which this command is: "
                     "give where it listens or sends, e.g. tcpin:127.0.0.1:5760 (the default), "
                     "udpin:127.0.0.1:14550 or udpout:127.0.0.1:14540")


def _radio_problem(args: argparse.Namespace) -> str | None:
    """The --sik-* options' one-line problem, before anything starts (None: none)."""
    from flyer.latency.sik_pty import link_path_problem

    if args.sik_radio is None:
        given = [o for o, v in (("--sik-flash", args.sik_flash),
                                ("--sik-firmware", args.sik_firmware)) if v is not None]
        if given:  # they would be ignored: no radio pair runs without --sik-radio
            return f"{' and '.join(given)} only with --sik-radio PATH (the emulated radio pair)"
        return None
    if problem := link_path_problem(args.sik_radio):
        return f"--sik-radio: {problem}"
    if args.sik_flash is not None:  # written after every save: unwritable, found mid-run
        return output_file_problem("--sik-flash", args.sik_flash)
    return None


async def _serve_behind_sik(cfg: Config, args: argparse.Namespace, stop: asyncio.Event,
                            params: dict[str, float]) -> None:  # fmt: skip
    """The vehicle on a loopback port of its own, the SiK pair in front of it."""
    import structlog

    from flyer.latency.sik_pty import FIRMWARES, start_emulator
    from flyer.link.url import parse_link_url
    from flyer.sim.autopilots import make_sim_vehicle

    log = structlog.get_logger("flyer.sim")
    firmware = args.sik_firmware or "2.2"
    async with asyncio.TaskGroup() as tasks:
        r = cfg.sim.radio
        emu = await start_emulator(tasks, link_path=args.sik_radio, state_path=args.sik_flash,
                                   version=FIRMWARES[firmware],
                                   jitter_ms=r.jitter_ms, loss_pct=r.loss_pct, seed=r.seed)
        # the vehicle writes to the air radio's port from boot, as to its TELEM UART
        url = parse_link_url(f"udpout:127.0.0.1:{emu.air_port}")
        vehicle = make_sim_vehicle(cfg.sim, url, params=params)
        emu.air_host_baud = vehicle.telem_baud  # its TELEM1 and the air radio must agree
        runner = tasks.create_task(vehicle.run(), name="sim-vehicle")
        await vehicle.started()
        log.info("sim vehicle behind an emulated SiK radio pair",
                 ground_radio=str(args.sik_radio), pty=emu.pty_path, firmware=firmware,
                 flash=str(args.sik_flash) if args.sik_flash else "in memory",
                 system_id=vehicle.system_id)
        print(f"ground radio: {args.sik_radio} -> {emu.pty_path} (open it as "
              f"serial:{args.sik_radio}:57600 until its SERIAL_SPEED changes)", flush=True)
        await stop.wait()
        runner.cancel()
        if emu.task is not None:
            emu.task.cancel()
