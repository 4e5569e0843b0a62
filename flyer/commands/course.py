"""`flyer course`: the paper's waypoint course (section IV), flown by the pilot model.

    flyer course generate --seed 1 --out COURSE.yaml
    flyer course --config configs/sim.yaml --course COURSE.yaml [--mode M] [--pilots 10]
                 [--seed 0] [--json c.json]

The course's other actions have their own modules: `--pilot live` and `report` in
course_live.py, `study` in study.py; `flyer score` and `flyer plot` in score.py.
A user's mistake (missing or bad course or config) is one line on stderr and exit
status 2. docs/evaluation.md explains the method.
"""

from __future__ import annotations

import argparse
import json
import math
import statistics
import sys
import time
from pathlib import Path
from typing import Any

from flyer.commands.common import EXIT_ERROR, EXIT_OK, EXIT_USAGE, load_or_report
from flyer.commands.course_common import (
    MAX_PILOTS,
    course_or_report,
    fail,
    protocol_arguments,
)
from flyer.commands.course_live import add_report_parser, cmd_course_live
from flyer.commands.study import add_study_parser

# The paper's Table II: evaluation, mean +- SD over 10 subjects per combination.
PAPER_TABLE_II = {
    "attitude": {"birdly": (97.3, 8.1), "rc": (71.1, 37.0)},
    "angular_velocity": {"birdly": (63.2, 38.1), "rc": (74.7, 33.5)},
}
# `flyer course generate`'s course shape: flag, flyer.course.course's default, metavar, help
SHAPE_FLAGS = (
    ("--spacing", "SPACING_M", "M", "distance between waypoints in m (default %(default)s)"),
    ("--radius", "RADIUS_M", "M", "keep waypoints this close to home (default %(default)s: "
     "inside the default 300 m geofence and its 40 m margin)"),
    ("--min-alt", "MIN_ALT_M", "M", "lowest waypoint altitude above home in m (default "
     "%(default)s)"),
    ("--max-alt", "MAX_ALT_M", "M", "highest waypoint altitude above home in m (default "
     "%(default)s)"),
    ("--max-turn", "MAX_TURN_DEG", "DEG", "largest change of direction from one leg to the "
     "next in deg (default %(default)s)"),
)


def register(sub: Any) -> None:
    from flyer.course import course as course_mod

    p = sub.add_parser("course", help="fly the paper's waypoint course (pilot model or a person)",
                       usage="flyer course --config FILE --course COURSE.yaml [--mode MODE] "
                       "[--pilot model] [--seed N] [--pilots N] [--json FILE]\n"
                       "       flyer course --pilot live --config RIG.yaml --course COURSE.yaml "
                       "[--mode MODE] [--subject ID] [--view HOST:PORT] [--max-time S] "
                       "[--protocol [--passive-s S] [--training-s S]] [--input-wait S] "
                       "[--json SESSION.json]\n"
                       "       flyer course study (--config FILE | --sessions S.json...) "
                       "[--subjects N] [--out DIR]\n"
                       "       flyer course report SESSION.json... [--json FILE]\n"
                       "       flyer course generate [--seed N] --out COURSE.yaml [--count N] "
                       "[--spacing M] [--radius M] [--min-alt M] [--max-alt M] [--max-turn DEG] "
                       "[--force]",
                       description="Fly a waypoint course in the simulator, faster than real "
                       "time, with a human-like pilot model, and score it (paper section IV). "
                       "`flyer course generate` makes a course file.")
    p.add_argument("--config", type=Path, help="YAML config (controller, safety, sim)")
    p.add_argument("--course", type=Path, help="course file (YAML)")
    p.add_argument("--mode", choices=("attitude", "angular_velocity"), default=None,
                   help="one mapping (default: both)")
    p.add_argument("--pilot", choices=("model", "live"), default="model",
                   help="who flies: the human-like pilot model (faster than real time), or "
                   "live: a person with the config's devices and the pilot view")
    p.add_argument("--subject", default="anonymous", metavar="ID",
                   help="live: who flies, as written in the session")
    p.add_argument("--view", default="", metavar="HOST:PORT",
                   help="live: where the pilot and operator views are served "
                   "(default 127.0.0.1:8080)")
    p.add_argument("--protocol", action="store_true",
                   help="live: the paper's protocol: passive flight, training, then the "
                   "evaluation on --course (durations: --passive-s, --training-s)")
    protocol_arguments(p, live=True)
    p.add_argument("--input-wait", type=float, default=30.0, metavar="SECONDS",
                   help="live: wait this long for the person's paddles or joystick before "
                   "anything starts; none by then: not started, exit 2 (default 30)")
    p.add_argument("--max-time", type=float, default=None, metavar="SECONDS",
                   help="live: end the session after this long steering (default: three "
                   "times the course at speed, plus a minute)")
    p.add_argument("--seed", type=int, default=0,
                   help="seed of the first pilot; pilot i has seed SEED+i (default 0)")
    p.add_argument("--pilots", type=int, default=1, help="how many seeded pilots per mapping")
    p.add_argument("--json", type=Path, default=None, metavar="FILE",
                   help="write every score (per pilot and waypoint) as JSON; live: the "
                   "session (default: course-session.json in the flight folder)")
    p.set_defaults(handler=cmd_course)
    gen_sub = p.add_subparsers(dest="course_action", metavar="ACTION")
    gen = gen_sub.add_parser("generate", help="write a seeded course file",
                             prog="flyer course generate",
                             description="A seeded course: COUNT waypoints about SPACING m "
                             "apart at different altitudes and directions, within RADIUS m "
                             "of home.")
    gen.add_argument("--seed", dest="course_seed", type=int, default=1, metavar="N",
                     help="the course's seed (default 1)")
    gen.add_argument("--out", type=Path, required=True, metavar="COURSE.yaml",
                     help="the course file to write")
    gen.add_argument("--count", type=int, default=course_mod.COUNT,
                     help="how many waypoints (default %(default)s, the paper's)")
    for flag, default, metavar, text in SHAPE_FLAGS:
        gen.add_argument(flag, type=float, default=getattr(course_mod, default),
                         metavar=metavar, help=text)
    gen.add_argument("--force", action="store_true", help="overwrite --out if it exists")
    gen.set_defaults(handler=cmd_generate)
    add_report_parser(gen_sub)
    add_study_parser(gen_sub)


# ---------------------------------------------------------------- flyer course generate


def cmd_generate(args: argparse.Namespace) -> int:
    from flyer.course.course import generate_course, save_course

    prog = "flyer course generate"
    out: Path = args.out
    if out.exists() and not args.force:
        return fail(prog, f"{out}: exists (--force to overwrite)")
    try:
        course = generate_course(
            args.course_seed, count=args.count, spacing_m=args.spacing, radius_m=args.radius,
            min_alt_m=args.min_alt, max_alt_m=args.max_alt, max_turn_deg=args.max_turn,
        )
    except ValueError as exc:
        return fail(prog, str(exc))
    try:
        save_course(course, out)
    except OSError as exc:
        return fail(prog, f"{out}: cannot write ({exc.strerror or exc})")
    far = max(math.hypot(w.north_m, w.east_m) for w in course.waypoints)
    alts = [w.alt_m for w in course.waypoints]
    print(f"{out}: {len(course.waypoints)} waypoints, seed {course.seed}, "
          f"{course.length_m():.0f} m long, within {far:.0f} m of home, "
          f"altitudes {min(alts):.0f}-{max(alts):.0f} m")
    return EXIT_OK


# ---------------------------------------------------------------- flyer course


def _sd(values: list[float]) -> float | None:
    return round(statistics.stdev(values), 2) if len(values) >= 2 else None


def cmd_course(args: argparse.Namespace) -> int:
    from flyer.course.fence import fence_fit
    from flyer.course.run import MODES, fly_course
    from flyer.course.scoring import Outcome

    prog = "flyer course"
    if args.config is None or args.course is None:
        return fail(prog, "--config FILE and --course COURSE.yaml are needed (or: "
                     "flyer course generate --seed N --out COURSE.yaml)")
    if not 1 <= args.pilots <= MAX_PILOTS:
        return fail(prog, f"--pilots: must be 1 to {MAX_PILOTS}, got {args.pilots}")
    cfg = load_or_report(args.config)
    if cfg is None:
        return EXIT_USAGE
    course = course_or_report(args.course, prog)
    if course is None:
        return EXIT_USAGE
    if args.pilot == "live":
        return cmd_course_live(args, cfg, course)
    fit = fence_fit(course, cfg.safety)
    if not fit.fits:  # the model's chain has no fence (docs/evaluation.md): it flies them
        print(f"{prog}: warning: {args.course}: {fit.line(len(course.waypoints))}; the pilot "
              "model flies them (its chain has no fence), a live session would refuse it",
              file=sys.stderr)
    modes = (args.mode,) if args.mode else MODES
    seeds = [args.seed + i for i in range(args.pilots)]
    print(f"{prog}: {args.course}: {len(course.waypoints)} waypoints, "
          f"{course.length_m():.0f} m; {args.pilots} pilot(s) x {len(modes)} mapping(s), "
          f"seeds {seeds[0]}..{seeds[-1]}", file=sys.stderr)
    started = time.perf_counter()
    mappings: dict[str, Any] = {}
    for mode in modes:
        pilots = []
        for i, seed in enumerate(seeds):
            t0 = time.perf_counter()
            run = fly_course(course, cfg, mode=mode, pilot_seed=seed)
            elapsed = time.perf_counter() - t0
            sc = run.score
            pilots.append({
                "seed": seed, "mean_pct": round(sc.mean_pct, 3), "sd_pct": round(sc.sd_pct, 3),
                "passed": sc.count(Outcome.PASSED), "missed": sc.count(Outcome.MISSED),
                "crashes": run.crashes, "lost": run.lost,
                "flight_time_s": round(run.flight_time_s, 2),
                "below_floor_s": round(run.below_floor_s, 2),
                "params": run.params.as_dict(),
                "waypoints": [r.as_dict() for r in sc.results],
                "elapsed_s": round(elapsed, 3),
            })
            print(f"{prog}: {mode} pilot {i + 1}/{len(seeds)} (seed {seed}): "
                  f"{sc.mean_pct:.1f} % ({pilots[-1]['passed']} passed, "
                  f"{pilots[-1]['missed']} missed, {run.crashes} crashed, {run.lost} lost), "
                  f"{run.flight_time_s:.0f} s flown in {elapsed:.2f} s", file=sys.stderr)
        means = [p["mean_pct"] for p in pilots]
        pooled = [w["score_pct"] for p in pilots for w in p["waypoints"]]
        per_waypoint = [round(statistics.fmean(p["waypoints"][k]["score_pct"] for p in pilots), 3)
                        for k in range(len(course.waypoints))]
        mappings[mode] = {
            "pilots": pilots,
            "mean_pct": round(statistics.fmean(means), 2),
            "sd_between_pilots_pct": _sd(means),
            "sd_all_waypoints_pct": _sd(pooled),
            "per_waypoint_mean_pct": per_waypoint,
            "mean_flight_time_s": round(statistics.fmean(p["flight_time_s"] for p in pilots), 1),
            "crashes": sum(p["crashes"] for p in pilots), "lost": sum(p["lost"] for p in pilots),
            "missed": sum(p["missed"] for p in pilots),
            "paper_table_ii": {k: {"mean_pct": m, "sd_pct": s}
                               for k, (m, s) in PAPER_TABLE_II[mode].items()},
        }
    elapsed_s = time.perf_counter() - started
    result = {
        "course": str(args.course), "course_seed": course.seed,
        "waypoints": len(course.waypoints), "course_length_m": round(course.length_m(), 1),
        "config": str(args.config), "pilot": args.pilot, "seed": args.seed,
        "pilot_seeds": seeds, "speed_mps": cfg.controller.speed_mps,
        "rate_hz": cfg.vehicle.rate_hz, "mappings": mappings, "elapsed_s": round(elapsed_s, 2),
    }
    _print_table(result)
    if args.json is not None:
        try:
            args.json.write_text(json.dumps(result, indent=1) + "\n")
        except OSError as exc:
            print(f"{prog}: --json {args.json}: cannot write ({exc.strerror or exc})",
                  file=sys.stderr)
            return EXIT_ERROR
    return EXIT_OK


def _print_table(result: dict[str, Any]) -> None:
    n = len(result["pilot_seeds"])
    print(f"course {result['course']} ({result['waypoints']} waypoints), {n} pilot(s), "
          f"{result['elapsed_s']:.1f} s")
    print(f"{'mapping':<18}{'mean %':>8}{'SD pilots':>11}{'SD all wp':>11}{'flight s':>10}"
          f"{'paper Birdly':>15}{'paper RC':>14}")
    for mode, m in result["mappings"].items():
        b, r = PAPER_TABLE_II[mode]["birdly"], PAPER_TABLE_II[mode]["rc"]
        sd_p = "-" if m["sd_between_pilots_pct"] is None else f"{m['sd_between_pilots_pct']:.1f}"
        sd_a = "-" if m["sd_all_waypoints_pct"] is None else f"{m['sd_all_waypoints_pct']:.1f}"
        print(f"{mode:<18}{m['mean_pct']:>8.1f}{sd_p:>11}{sd_a:>11}"
              f"{m['mean_flight_time_s']:>10.0f}"
              f"{f'{b[0]} ± {b[1]}':>15}{f'{r[0]} ± {r[1]}':>14}")

