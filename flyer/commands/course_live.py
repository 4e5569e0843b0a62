"""`flyer course --pilot live` and `flyer course report`: a person's session of the
course, written as a session file, and session files gathered in the paper's Table II form.

    flyer course --pilot live --config rig.yaml --course COURSE.yaml [--subject ID]
                 [--view HOST:PORT] [--json SESSION.json]
    flyer course report SESSION.json... [--json FILE] [--include-incomplete]

A user's mistake (a config without a person's input, a bad --view, an unreadable session
file) is one line on stderr and exit status 2. docs/evaluation.md explains the method.
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path
from typing import Any

from flyer.commands.common import (
    EXIT_ERROR,
    EXIT_OK,
    EXIT_USAGE,
    install_signals,
    run_reporting_link_errors,
    view_port_problem,
)
from flyer.commands.course_common import fail, protocol_or_report

MAX_FILE_BYTES = 16 << 20


def add_report_parser(actions: Any) -> None:
    """`flyer course report`, under `flyer course`'s actions."""
    rep = actions.add_parser("report", help="sessions in the paper's Table II form",
                             prog="flyer course report",
                             description="Aggregate `flyer course --pilot live` sessions: "
                             "mean and SD per mapping and input device, beside the paper's "
                             "Table II.")
    rep.add_argument("sessions", type=Path, nargs="+", metavar="SESSION.json",
                     help="session files written by `flyer course --pilot live`")
    rep.add_argument("--json", dest="report_json", type=Path, default=None, metavar="FILE",
                     help="also write the table as JSON")
    rep.add_argument("--include-incomplete", action="store_true",
                     help="also count sessions that did not complete their course (left out "
                     "by default, and said how many)")
    rep.set_defaults(handler=cmd_report)


def _outside_fence(cfg: Any, course: Any, protocol: Any) -> str | None:
    """Why a course of this session lies where the daemon's fence keeps the vehicle from,
    or None: the evaluation's (--course), and with --protocol its passive and training."""
    from flyer.course.fence import fence_fit

    checked = [("--course", course, False)]
    if protocol is not None:
        passive, training, _ = protocol.courses(cfg.controller.speed_mps)
        checked += [("the protocol's passive course", passive, True),
                    ("the protocol's training course", training, True)]
    for what, flown, generated in checked:
        if flown is not None and not (fit := fence_fit(flown, cfg.safety)).fits:
            return f"{what}: {fit.line(len(flown.waypoints), generated)}"
    return None


def cmd_course_live(args: argparse.Namespace, cfg: Any, course: Any) -> int:
    """A person flies the course with the rig's devices and the pilot view."""
    import asyncio

    from flyer import logs
    from flyer.course.live import NoInputError, fly_live_course, paddles_device, wait_for_input
    from flyer.daemon import prepare_process
    from flyer.link.mavlink import LinkError
    from flyer.view.server import ViewError, parse_view_address

    prog = "flyer course --pilot live"
    paddles = cfg.inputs.paddles
    if paddles.source in ("scripted", "none"):  # nobody's hands: not a live session
        return fail(prog, f"{args.config}: inputs.paddles.source is {paddles.source}: the "
                    "simulator's scripted pilot would fly, not a person; use the rig's "
                    "paddles (source serial or ascii) or a joystick (configs/rig.yaml)")
    if paddles_device(paddles) == "sim":
        print(f"{prog}: not live: {args.config} puts a fake device (sim) on the paddles, "
              "the scripted pilot's hands; its session is recorded as input 'simulated'",
              file=sys.stderr)
    try:
        view_at = parse_view_address(args.view)
    except ValueError as exc:
        return fail(prog, f"--view: {exc}")
    if not 0 < args.input_wait <= 3600:
        return fail(prog, f"--input-wait: must be more than 0 s, at most 3600, got "
                    f"{args.input_wait:g}")
    if args.max_time is not None and not args.max_time > 0:
        return fail(prog, f"--max-time: must be a positive number of seconds, got "
                    f"{args.max_time}")
    protocol = None
    if args.protocol:
        protocol = protocol_or_report(args, prog)
        if protocol is None:
            return EXIT_USAGE
    if args.mode:
        cfg = cfg.model_copy(update={"controller": cfg.controller.model_copy(
            update={"mode": args.mode})})
    if problem := _outside_fence(cfg, course, protocol):  # the fence, not the person, scored
        return fail(prog, problem + ": not started (nothing armed, no session written)")
    problem = view_port_problem(*view_at)  # before the session starts the vehicle
    if problem is not None:
        return fail(prog, problem)
    logs.configure(cfg.logging.level, cfg.logging.json_logs)
    prepare_process()
    host, port = view_at
    phases = "" if protocol is None else (
        f"protocol: {protocol.passive_s:g} s passive, {protocol.training_s:g} s training, then ")
    print(f"{prog}: subject {args.subject}, {cfg.controller.mode} mapping, "
          f"{cfg.inputs.paddles.source} input, {phases}{len(course.waypoints)} waypoints; "
          f"pilot view http://{host}:{port}/pilot", file=sys.stderr)

    async def main() -> tuple[dict[str, Any], dict[str, Any]] | bool:
        stop = asyncio.Event()
        install_signals(stop)
        # No person, no session (issue 29): nothing arms before their device speaks.
        if paddles_device(paddles) != "sim":
            print(f"{prog}: waiting for the person's input ({paddles.source}, "
                  f"{paddles_device(paddles)}), at most {args.input_wait:g} s",
                  file=sys.stderr)
        try:
            await wait_for_input(cfg, args.input_wait)
        except NoInputError as exc:
            print(f"{prog}: {exc}: not started (nothing armed, no session written)",
                  file=sys.stderr)
            return False
        return await fly_live_course(
            cfg, course, stop=stop, subject=args.subject, view_at=view_at,
            course_path=str(args.course), config_path=str(args.config),
            watch_terminal=sys.stdin.isatty(), max_time_s=args.max_time, protocol=protocol,
        )

    result = run_reporting_link_errors(main, (LinkError, ViewError), "flyer course")
    if not result:
        return EXIT_USAGE
    record, summary = result
    return _write_session(args, record, summary, prog)


def _write_session(args: argparse.Namespace, record: dict[str, Any], summary: dict[str, Any],
                   prog: str) -> int:  # fmt: skip
    out: Path | None = args.json
    if out is None:
        folder = summary.get("flight_dir")
        out = Path(folder) / "course-session.json" if folder else Path(
            f"course-session-{args.subject}-{int(record['started_unix_s'])}.json")
    try:
        out.write_text(json.dumps(record, indent=1) + "\n")
    except OSError as exc:
        print(f"{prog}: {out}: cannot write ({exc.strerror or exc})", file=sys.stderr)
        return EXIT_ERROR
    print(f"{prog}: {record['mean_pct']:.1f} % over {record['waypoint_count']} waypoints "
          f"({record['passed']} passed, {record['missed']} missed, {record['lost']} lost, "
          f"{record['not_reached']} not reached; {record['stopped_by']}); session {out}",
          file=sys.stderr)
    print(out)
    return EXIT_OK


def read_sessions(paths: list[Path], check: Any, prog: str) -> tuple[list[Any], int]:
    """(what `check(data, source)` made of each readable file, how many were rejected),
    each rejection one line per problem on stderr (hostile files: a size cap, JSON)."""
    from flyer.course.report import SessionError

    read, bad = [], 0
    for path in paths:
        try:
            if path.stat().st_size > MAX_FILE_BYTES:
                raise SessionError([f"{path}: too large for a session file"])
            read.append(check(json.loads(path.read_text(encoding="utf-8")), str(path)))
        except SessionError as exc:
            bad += 1
            for line in exc.problems:
                print(f"{prog}: {line}", file=sys.stderr)
        except OSError as exc:
            bad += 1
            print(f"{prog}: {path}: cannot read ({exc.strerror or exc})", file=sys.stderr)
        except (UnicodeDecodeError, ValueError, RecursionError) as exc:
            bad += 1
            print(f"{prog}: {path}: not JSON ({str(exc)[:80]})", file=sys.stderr)
    return read, bad


def cmd_report(args: argparse.Namespace) -> int:
    from flyer.course.report import aggregate, check_session, table_lines

    prog = "flyer course report"
    sessions, bad = read_sessions(args.sessions, check_session, prog)
    if not sessions:
        return fail(prog, "no session could be read")
    incomplete = [s for s in sessions if not s.completed]
    if incomplete and not args.include_incomplete:  # issue 29: what was not flown is not counted
        print(f"{prog}: {len(incomplete)} incomplete session(s) left out (their course was "
              "not finished: " + ", ".join(s.source for s in incomplete[:5])
              + (", ..." if len(incomplete) > 5 else "")
              + "); --include-incomplete counts them", file=sys.stderr)
        sessions = [s for s in sessions if s.completed]
        if not sessions:
            return fail(prog, "no complete session to report")
    rows = aggregate(sessions)
    left_out = len(incomplete) if not args.include_incomplete else 0
    print(f"{len(sessions)} session(s), {bad} rejected, {left_out} incomplete left out; mean "
          "and SD in %, beside the paper's Table II (10 subjects each)")
    for line in table_lines(rows):
        print(line)
    if args.report_json is not None:
        try:
            args.report_json.write_text(json.dumps(
                {"rows": rows, "rejected": bad, "incomplete_left_out": left_out}, indent=1)
                + "\n")
        except OSError as exc:
            print(f"{prog}: --json {args.report_json}: cannot write ({exc.strerror or exc})",
                  file=sys.stderr)
            return EXIT_ERROR
    return EXIT_USAGE if bad else EXIT_OK
