"""`flyer radio show | apply | restore`: the SiK radio pair on the vehicle link's port.

- show: both radios' firmware and parameters, what differs from the rig's profile
  (`vehicle.radio_profile`), and the latency and capacity those settings give flyer's
  stream by the model (flyer.latency.sik_estimate).
- apply: the profile on both radios (flyer.radio.setup: remote first, saved, rebooted,
  read back); what they held before is kept (the journal) for `restore`.
- restore: both radios back to what `apply` found.

Refused while the vehicle reports itself armed (its HEARTBEAT, listened to before the
radio is touched): command mode stops the telemetry for seconds. Exit 0 done, 1 the
radios did not do it (the line says what each now holds), 2 a usage or config problem
(a port that is not there or does not open among them, said before any listening).
"""

from __future__ import annotations

import argparse
import asyncio
import sys
import time
from pathlib import Path
from typing import Any

from flyer.commands.common import EXIT_ERROR, EXIT_OK, EXIT_USAGE, load_or_report


def register(sub: Any) -> None:
    p = sub.add_parser(
        "radio", help="show, set up or restore the SiK telemetry radios",
        description="Read or set both SiK radios (the ground radio on vehicle.link's serial "
                    "port, the vehicle's over the air). Exit status: 0 done, 1 the radios did "
                    "not do it (the message says what each holds), 2 usage or config error.")
    p.add_argument("action", choices=("show", "apply", "restore"),
                   help="show both radios; apply vehicle.radio_profile; restore what apply found")
    p.add_argument("--config", type=Path, required=True,
                   help="the rig's config: vehicle.link (serial:PORT:BAUD), "
                        "vehicle.radio_profile")
    p.add_argument("--port", default=None, help="the ground radio's port (default: vehicle.link's)")
    p.add_argument("--baud", type=int, default=None,
                   help="try only this baud (default: vehicle.link's, then 57600, 115200, ...)")
    p.add_argument("--journal", type=Path, default=None,
                   help="where apply keeps what it found (default: vehicle.radio_journal, "
                        "else $XDG_STATE_HOME/flyer/radio-PORT.json)")
    p.add_argument("--link-timeout", type=float, default=20.0, metavar="SECONDS",
                   help="how long to wait for the link after the reboot (default 20)")
    p.add_argument("--json", action="store_true", help="show: print one JSON object")
    p.set_defaults(handler=cmd_radio)


def cmd_radio(args: argparse.Namespace) -> int:
    cfg = load_or_report(args.config)
    if cfg is None:
        return EXIT_USAGE
    link = cfg.vehicle.link
    port = args.port or (link.device if link.scheme == "serial" else None)
    if not port:
        print(f"flyer radio: vehicle.link is {link}, not a serial port: give --port "
              "(the ground radio's serial port)", file=sys.stderr)
        return EXIT_USAGE
    if args.action == "apply" and not cfg.vehicle.radio_profile:
        print(f"flyer radio apply: {args.config} has no vehicle.radio_profile to apply",
              file=sys.stderr)
        return EXIT_USAGE
    if args.link_timeout <= 0:
        print("flyer radio: --link-timeout must be positive", file=sys.stderr)
        return EXIT_USAGE
    from flyer.link import runtime

    try:
        return int(runtime.run(lambda: radio_main(args.action, cfg, port, args), "asyncio"))
    except KeyboardInterrupt:  # Ctrl-C before the handler was in place
        print("flyer radio: interrupted", file=sys.stderr)
        return EXIT_ERROR


def _say(text: str) -> None:
    print(text, flush=True)


async def radio_main(action: str, cfg: Any, port: str, args: Any) -> int:
    """The whole command on the running loop (tests call it as it is)."""
    from flyer.radio import setup
    from flyer.radio.at_session import AtError
    from flyer.radio.journal import Journal, JournalError, default_path

    journal_path = args.journal or cfg.vehicle.radio_journal or default_path(port)
    try:
        journal = Journal.load(Path(journal_path), port)
    except JournalError as exc:
        print(f"flyer radio: {exc}", file=sys.stderr)
        return EXIT_USAGE
    if action == "restore" and journal.before is None:
        print(f"flyer radio restore: nothing to restore: {journal_path} holds no settings "
              "found before an apply", file=sys.stderr)
        return EXIT_USAGE
    link = cfg.vehicle.link
    first = args.baud or (link.baud if link.scheme == "serial" and link.device == port else 57600)
    bauds = [first] if args.baud else [first, *setup.USUAL_BAUDS]
    if problem := setup.port_problem(port, first):  # before 3 s of listening to nothing
        print(f"flyer radio {action}: {problem}", file=sys.stderr)
        return EXIT_USAGE
    armed = await setup.vehicle_armed(port, bauds[:2], cfg.vehicle.target_system)
    if armed:
        print(f"flyer radio {action}: {setup.ARMED_REFUSAL}: disarm first, nothing was "
              "changed", file=sys.stderr)
        return EXIT_ERROR
    if armed is None:
        _say(f"no heartbeat from the vehicle in {setup.ARMED_LISTEN_S:g} s: whether it is "
             "armed cannot be known (off, or the radios not linked); going on")
    radio = setup.RadioPort(port, bauds, _say)
    v = cfg.vehicle
    autopilot = None
    if v.radio_autopilot_port is not None and v.radio_air_serial_speed is not None:
        autopilot = setup.AutopilotPort(
            f"{v.radio_autopilot_port}_BAUD", v.radio_air_serial_speed, v.source_system,
            v.source_component, v.target_system, v.target_component)
    task = asyncio.current_task()
    loop = asyncio.get_running_loop()
    import signal

    cancelled = False

    def on_signal() -> None:
        nonlocal cancelled
        cancelled = True
        if task is not None:
            task.cancel()

    for sig in (signal.SIGINT, signal.SIGTERM):
        loop.add_signal_handler(sig, on_signal)
    try:
        await radio.connect()
        if action == "show":
            return await _show(radio, cfg, journal, args.json)
        if action == "apply":
            profile = dict(cfg.vehicle.radio_profile)
            done = await setup.change(
                radio, journal, "apply",
                lambda found: setup.targets_for(profile, found, autopilot), _say,
                link_timeout_s=args.link_timeout, autopilot=autopilot)  # fmt: skip
            _say(f"applied and read back: local {_summary(done.local.params)}; "
                 f"remote {_summary(done.remote.params if done.remote else {})}")
            _say(f"what they held before is kept in {journal.path} for `flyer radio restore`")
            return EXIT_OK
        before = journal.before
        assert before is not None
        done = await setup.change(radio, journal, "restore", lambda found: before, _say,
                                  link_timeout_s=args.link_timeout,
                                  autopilot=_restoring(before, autopilot, v))
        journal.clear()
        _say(f"restored and read back: local {_summary(done.local.params)}; "
             f"remote {_summary(done.remote.params if done.remote else {})}")
        return EXIT_OK
    except AtError as exc:
        print(f"flyer radio {action}: {exc}", file=sys.stderr)
        return EXIT_ERROR
    except setup.RadioSetupError as exc:
        print(f"flyer radio {action}: {exc}", file=sys.stderr)
        return EXIT_ERROR
    except asyncio.CancelledError:
        if not cancelled:
            raise
        where = setup.holdings_line(journal) if journal.pending else (
            "nothing was changed" if not journal.pending else "")
        print(f"flyer radio {action}: interrupted: {where or 'nothing was changed'}"
              + ("; run it again, or `flyer radio restore`" if journal.pending else ""),
              file=sys.stderr)  # fmt: skip
        return EXIT_ERROR
    finally:
        for sig in (signal.SIGINT, signal.SIGTERM):
            loop.remove_signal_handler(sig)
        await radio.close()


def _restoring(before: dict[str, dict[str, int]], autopilot: Any, v: Any) -> Any:
    """The autopilot's port as apply found it, if apply changed it (whatever the config now
    says): restore sets it back before the air radio, or the two would not talk."""
    from flyer.radio import setup

    found = before.get("autopilot")
    if not found:
        return None
    ((param, speed),) = found.items()
    return setup.AutopilotPort(param, speed, v.source_system, v.source_component,
                               v.target_system, v.target_component)  # fmt: skip


def _summary(params: dict[str, int]) -> str:
    from flyer import sik_params as sp

    return sp.describe(params, [n for n in ("SERIAL_SPEED", "AIR_SPEED", "NETID", "ECC",
                                            "MAVLINK", "MAX_WINDOW") if n in params])


async def _show(radio: Any, cfg: Any, journal: Any, as_json: bool) -> int:
    import json

    from flyer import sik_params as sp
    from flyer.latency.sik_estimate import StreamSizes, estimate
    from flyer.radio import setup

    reading = await radio.read()
    profile = dict(cfg.vehicle.radio_profile or {})
    out: dict[str, Any] = {"port": reading.port, "baud": reading.baud,
                           "local": {"firmware": reading.local.banner,
                                     "params": reading.local.params}}  # fmt: skip
    lines = [f"port {reading.port} at {reading.baud} baud",
             f"local radio: {reading.local.banner}", "  " + sp.describe(reading.local.params)]
    if reading.remote is None:
        out["remote"] = None
        lines.append("remote radio: out of reach (no answer to RTI over the air)")
    else:
        out["remote"] = {"firmware": reading.remote.banner, "params": reading.remote.params}
        lines += [f"remote radio: {reading.remote.banner}",
                  "  " + sp.describe(reading.remote.params)]
        bad = sp.link_mismatches(reading.local.params, reading.remote.params)
        if bad:
            lines.append("  the radios differ in " + ", ".join(bad) + ": they link only "
                         "while they run different settings than these (a reboot splits them)")
    if profile:
        off = {}
        if reading.remote is not None:
            target = setup.targets_for(profile, reading)
            off = {"local": setup.differences(target["local"], reading.local.params),
                   "remote": setup.differences(target["remote"], reading.remote.params)}
        else:
            off = {"local": setup.differences({**reading.local.params, **profile},
                                              reading.local.params)}  # fmt: skip
        out["differs_from_profile"] = off
        for end, diff in off.items():
            lines.append(f"{end} radio vs vehicle.radio_profile: " + (
                "holds it" if not diff else "differs: " + ", ".join(
                    f"{n} {(reading.local if end == 'local' else reading.remote).params[n]}"  # type: ignore[union-attr]
                    f" (profile {v})" for n, v in diff.items())))
    model = reading.linked_model()
    if model is not None:
        t = time.perf_counter()
        est = estimate(model, rate_hz=cfg.vehicle.rate_hz, telemetry_hz=cfg.vehicle.telemetry_hz,
                       gimbal=cfg.feedback.gimbal.enabled, sizes=StreamSizes.measured(),
                       seconds=20)  # fmt: skip
        del t
        out["model"] = {"window_ms": round(model.window_s * 1e3, 2),  # type: ignore[attr-defined]
                        "round_ms": round(model.cycle_s * 1e3, 2),  # type: ignore[attr-defined]
                        **est.as_dict()}
        lines.append(
            f"by the model, flyer's stream ({cfg.vehicle.rate_hz:g} Hz up, telemetry "
            f"{cfg.vehicle.telemetry_hz:g} Hz down): hand -> vehicle p50 {est.up_p50_ms:.0f} / "
            f"p99 {est.up_p99_ms:.0f} ms, vehicle -> platform p50 {est.down_p50_ms:.0f} / p99 "
            f"{est.down_p99_ms:.0f} ms; load {est.up_load_bytes_per_s / 1e3:.1f} / "
            f"{est.down_load_bytes_per_s / 1e3:.1f} kB/s of ~{est.capacity_bytes_per_s / 1e3:.1f}"
            f" kB/s each way" + (f"; telemetry lost {est.down_lost_pct:.0f} %: it does not fit"
                                 if est.down_lost_pct > 1 else ""))  # fmt: skip
    if journal.pending:
        lines.append(f"an unfinished {journal.op} ({journal.path}): {setup.holdings_line(journal)}")
        out["unfinished"] = {"op": journal.op, "step": journal.step}
    print(json.dumps(out) if as_json else "\n".join(lines), flush=True)
    return EXIT_OK
