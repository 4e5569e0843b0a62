"""`flyer latency-test`: the paper's Fig. 11 experiment, on any link.

The paper's protocol by default: commands of `--size` 21 bytes from the laptop, and
feedback of `--reply-size` 56 bytes sent by the far end at the same rate, each carrying
the newest command it has seen; a command's round trip is its emission to the first
feedback that carries it (flyer.latency.farend, flyer.latency.sweep). `--reply-size 0`:
the far end echoes each command instead. Each frequency runs a warm-up (`--warmup`,
excluded) then `--seconds` of steady state.

Links:
- `loopback-radio` (default): emulated radios (`--radio sik,xbee-pro,xbee-wifi`: each
  in its own relay, all at once) whose far end is emulated on the radio's own clock;
  a SiK pair at any S parameters (`--radio sik,sik:AIR_SPEED=250,MAX_WINDOW=8`) or at the
  config's `vehicle.radio_profile` (`--radio sik,sik-profile --config FILE`).
- `serial:DEVICE:BAUD`: a real radio whose far end has TX tied to RX (a loopback plug:
  echo only).
- `udp:HOST:PORT`: a WiFi / IP link with `flyer echo --listen HOST:PORT` at the far end.
"""

from __future__ import annotations

import argparse
import asyncio
import csv
import itertools
import json
import math
import sys
import time
from pathlib import Path
from typing import Any

from flyer.commands.latency_sweep import (
    DEFAULT_REPLY_SIZE,
    DEFAULT_SECONDS,
    DEFAULT_WARMUP_S,
    LinkSpec,
    SweepPlan,
    ms_text,
    nothing_back_hint,
    parse_link,
    parse_rates,
    pct_text,
    run_sweep,
)
from flyer.latency.devices import label as device_label
from flyer.latency.probe import COMMAND_MIN_SIZE, FEEDBACK_MIN_SIZE, MAX_SIZE, MIN_SIZE

EXIT_OK, EXIT_ERROR, EXIT_USAGE = 0, 1, 2
DEFAULT_RATES = "5,10,20,30,40,50,60"
# what the paper reports (Fig. 11 and Table II), drawn beside the emulated figures
PAPER = {"xbee_wifi_lowest_ms": 56.5, "chosen_hz": 30, "sik_loss_100m_pct": 2.0,
         "xbee_pro_loss_100m_pct": 2.6}  # fmt: skip


# -------------------------------------------------------------------- output
def table(result: dict[str, Any]) -> str:
    """One table: a block of rows per device."""
    blocks = []
    for dev in result["devices"]:
        radio = dev.get("radio")
        head = ["rate Hz", "sent", "recv", "loss %", "up %", "down %", "rtt med", "p95",
                "p99", "max ms", "growth", "reord", "dup"]  # fmt: skip
        if radio:
            head += ["queue B", "dropped"]
        lines = [" ".join(f"{h:>8}" for h in head)]
        for row in dev["rows"]:
            trend = row.get("rtt_trend") or {}
            cells = [f"{row['rate_hz']:g}", str(row["sent"]), str(row["received"]),
                     pct_text(row["loss_pct"]),
                     pct_text((row.get("uplink") or {}).get("loss_pct")),
                     pct_text((row.get("downlink") or {}).get("loss_pct")),
                     ms_text(row, "median"), ms_text(row, "p95"), ms_text(row, "p99"),
                     ms_text(row, "max"),
                     pct_text(trend.get("growth_ms")), str(row["reordered"]),
                     str(row["duplicated"])]  # fmt: skip
            if radio:
                r = row.get("radio") or {}
                cells += [str(r.get("max_queue_bytes", "-")), str(r.get("dropped", "-"))]
            lines.append(" ".join(f"{c:>8}" for c in cells))
        title = (f"{dev['label']} over {dev['link']}: {dev['size_bytes']}-byte commands, "
                 + (f"{dev['reply_size_bytes']}-byte feedback at the same rate"
                    if dev["reply_size_bytes"] else "echoed"))  # fmt: skip
        if radio:
            title += (f" (capacity {radio['capacity_bytes_per_s']:.0f} B/s each way, "
                      f"buffer drains in {radio['buffer_drain_ms']:.0f} ms)")
        blocks.append("\n".join([title, *lines]))
    return "\n\n".join(blocks)


CSV_COLUMNS = ("device", "rate_hz", "sent", "received", "loss_pct", "uplink_loss_pct",
               "downlink_loss_pct", "rtt_median_ms", "rtt_p95_ms", "rtt_p99_ms",
               "rtt_max_ms", "rtt_growth_ms", "reordered", "duplicated", "corrupt",
               "radio_max_queue_bytes", "radio_dropped", "radio_air_lost")  # fmt: skip


def write_csv(result: dict[str, Any], path: Path) -> None:
    with path.open("w", newline="") as f:
        w = csv.writer(f)
        w.writerow(CSV_COLUMNS)
        for dev in result["devices"]:
            for row in dev["rows"]:
                rtt = row["rtt_ms"] or {}
                radio = row.get("radio") or {}
                trend = row.get("rtt_trend") or {}
                w.writerow([dev["name"], row["rate_hz"], row["sent"], row["received"],
                            row["loss_pct"], (row.get("uplink") or {}).get("loss_pct"),
                            (row.get("downlink") or {}).get("loss_pct"), rtt.get("median"),
                            rtt.get("p95"), rtt.get("p99"), rtt.get("max"),
                            trend.get("growth_ms"), row["reordered"], row["duplicated"],
                            row["corrupt"], radio.get("max_queue_bytes"), radio.get("dropped"),
                            radio.get("air_lost")])  # fmt: skip


def write_plot(result: dict[str, Any], path: Path, pyplot: Any) -> None:
    """The paper's Fig. 11: round trip (top) and loss (bottom) against frequency, a line
    per device, the paper's reported figures marked beside them."""
    nan = math.nan
    fig, (ax, ax2) = pyplot.subplots(2, 1, figsize=(7.5, 6.4), sharex=True,
                                     gridspec_kw={"height_ratios": [3, 2]})  # fmt: skip
    devices = result["devices"]
    gap = min((b - a for a, b in itertools.pairwise(sorted(
        {r["rate_hz"] for d in devices for r in d["rows"]}))), default=5.0)  # fmt: skip
    width = min(0.8 * gap, 5.0) / max(1, len(devices))
    for k, dev in enumerate(devices):
        rows = dev["rows"]
        rates = [r["rate_hz"] for r in rows]
        med = [r["rtt_ms"]["median"] if r["rtt_ms"] else nan for r in rows]
        p95 = [r["rtt_ms"]["p95"] if r["rtt_ms"] else nan for r in rows]
        line, = ax.plot(rates, med, "o-", label=f"{dev['label']}: median")
        ax.plot(rates, p95, "--", color=line.get_color(), alpha=0.6, linewidth=1,
                label=f"{dev['label']}: p95")  # fmt: skip
        loss = [r["loss_pct"] if r["loss_pct"] is not None else nan for r in rows]
        offset = (k - (len(devices) - 1) / 2) * width
        ax2.bar([x + offset for x in rates], loss, width=width, color=line.get_color(),
                alpha=0.75, label=dev["label"])  # fmt: skip
    for a in (ax, ax2):
        a.axvline(PAPER["chosen_hz"], color="grey", linestyle=":", linewidth=1)
    ax.axhline(PAPER["xbee_wifi_lowest_ms"], color="black", linestyle=":", linewidth=1)
    ax2.plot([PAPER["chosen_hz"]], [PAPER["sik_loss_100m_pct"]], "k*", markersize=9,
             label=f"paper Table II: 3DR {PAPER['sik_loss_100m_pct']} % at 100 m")
    ax2.plot([PAPER["chosen_hz"]], [PAPER["xbee_pro_loss_100m_pct"]], "kx", markersize=8,
             label=f"paper Table II: XBee Pro {PAPER['xbee_pro_loss_100m_pct']} % at 100 m")
    ax.set_ylabel("round trip, command to feedback (ms)"
                  if all(d["reply_size_bytes"] for d in devices) else "round trip (ms)")
    ax.set_yscale("log")
    ticks = [t for t in (5, 10, 20, 50, 100, 200, 500, 1000, 2000, 5000)
             if ax.get_ylim()[0] <= t <= ax.get_ylim()[1]]  # fmt: skip
    ax.set_yticks(ticks, [f"{t:g}" for t in ticks])
    ax.minorticks_off()
    ax.grid(True, which="major", alpha=0.3)
    # labels placed in axes fractions along one axis, data along the other
    ax.text(0.99, PAPER["xbee_wifi_lowest_ms"], f"paper: XBee Wi-Fi lowest, "
            f"{PAPER['xbee_wifi_lowest_ms']} ms", transform=ax.get_yaxis_transform(),
            ha="right", va="bottom", fontsize=7)  # fmt: skip
    ax.text(PAPER["chosen_hz"], 0.02, "paper: 30 Hz chosen ", transform=ax.get_xaxis_transform(),
            ha="right", va="bottom", fontsize=7, rotation=90)  # fmt: skip
    long_labels = max(len(d["label"]) for d in devices) > 40  # a SiK profile's settings
    ax.legend(fontsize=6.5, loc="upper left", ncol=1 if long_labels else 2, framealpha=0.8)
    ax2.set_xlabel("emission frequency of commands and feedback (Hz)")
    ax2.set_ylabel("packets lost (%)")
    top = max([5.0] + [r["loss_pct"] * 1.25 for d in devices for r in d["rows"]
                       if r["loss_pct"] is not None])  # fmt: skip
    ax2.set_ylim(0, top)
    ax2.legend(fontsize=6.5, loc="upper left")
    d0 = devices[0]
    ax.set_title(f"emulated, {d0['size_bytes']}-byte commands"
                 + (f", {d0['reply_size_bytes']}-byte feedback" if d0["reply_size_bytes"] else "")
                 + (f", {d0['seconds']:g} s steady state a rate" if d0.get("seconds") else ""),
                 fontsize=9)  # fmt: skip
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    pyplot.close(fig)


# -------------------------------------------------------------------- the command
RADIO_FLAGS = (
    # flag, parameter field, type, help
    ("--baud", "baud", int, "serial rate at each radio (baud); every device"),
    ("--air-rate-kbps", "air_rate_kbps", float, "SiK: air data rate (kbit/s)"),
    ("--max-window-ms", "max_window_ms", float, "SiK: longest TDM transmit window (ms)"),
    ("--jitter-ms", "jitter_ms", float, "SiK: random extra delay of each air packet, up to (ms)"),
    ("--loss-pct", "loss_pct", float, "air packets lost (%%); every device"),
    ("--seed", "seed", int, "seed of the loss, jitter and backoff; every device"),
    ("--buffer-bytes", "buffer_bytes", int, "the radio's serial buffer toward the air (bytes)"),
)


def _radio_overrides(args: argparse.Namespace) -> dict[str, Any]:
    values = {name: getattr(args, name) for _, name, _, _ in RADIO_FLAGS
              if getattr(args, name) is not None}  # fmt: skip
    if args.ecc:
        values["ecc"] = True
    for name in ("baud", "buffer_bytes"):
        if name in values and not 1 <= values[name] <= 10_000_000:
            raise ValueError(f"--{name.replace('_', '-')}: must be 1..10000000, got {values[name]}")
    if "air_rate_kbps" in values and values["air_rate_kbps"] > 1000:
        raise ValueError(f"--air-rate-kbps: must be at most 1000, got {values['air_rate_kbps']}")
    if "max_window_ms" in values and values["max_window_ms"] > 1000:
        raise ValueError(f"--max-window-ms: must be at most 1000, got {values['max_window_ms']}")
    return values


def _devices(
    args: argparse.Namespace, spec: LinkSpec, reply_bytes: int
) -> list[tuple[str, Any, str]]:
    """(name, radio parameters, label) for each device to sweep; ValueError: one line."""
    from flyer.latency.devices import PROFILE, device_params, parse_devices

    overrides = _radio_overrides(args)
    if spec.kind != "loopback-radio":
        if args.radio is not None:
            raise ValueError("--radio: only with --link loopback-radio (the emulated radios)")
        if overrides:
            print("flyer latency-test: note: the radio flags only shape --link loopback-radio",
                  file=sys.stderr)
        return [("", None, str(spec))]
    names = parse_devices(args.radio or "sik")
    profile = _config_profile(args.config) if PROFILE in names else None
    out, unused_all = [], None
    for name in names:
        params, unused = device_params(name, overrides, profile)
        _check_frames_fit(name, params, args.size, reply_bytes, "buffer_bytes" in overrides)
        unused_all = set(unused) if unused_all is None else unused_all & set(unused)
        out.append((name, params, device_label(name, profile)))
    if unused_all:
        flags = ", ".join("--" + u.replace("_", "-") for u in sorted(unused_all))
        raise ValueError(f"{flags}: no such setting on {', '.join(names)}")
    return out


def _check_frames_fit(
    name: str, params: Any, size_bytes: int, reply_bytes: int, buffer_given: bool
) -> None:
    """The emulated radios queue whole frames: one larger than a buffer it must pass
    through would be dropped every time, a 100 % loss that says nothing about the radio.
    Commands and their replies each go through both buffers (toward the air at the
    sending radio, toward the serial port at the other). ValueError: one line."""
    frame_bytes = max(size_bytes, reply_bytes)
    what = "feedback frame" if reply_bytes >= size_bytes else "command"
    buffers = (("buffer toward the air", params.buffer_bytes, buffer_given),
               ("buffer toward the serial port", params.out_buffer_bytes, False))
    for buffer, cap_bytes, flag in buffers:
        if cap_bytes >= frame_bytes:
            continue
        who = f"--buffer-bytes {cap_bytes}" if flag else name
        raise ValueError(f"{who}: the {cap_bytes}-byte {buffer} cannot hold one "
                         f"{frame_bytes}-byte {what} of this test (the emulation queues whole "
                         "frames: every one would be dropped)")  # fmt: skip


def _config_profile(path: Path | None) -> dict[str, int]:
    """`sik-profile`'s S parameters: the config's vehicle.radio_profile (ValueError: one line)."""
    from flyer.config import ConfigError, load_config
    from flyer.latency.devices import PROFILE, checked_profile

    if path is None:
        raise ValueError(f"--radio {PROFILE}: give --config FILE (its vehicle.radio_profile)")
    try:
        cfg = load_config(path)
    except ConfigError as exc:
        raise ValueError(f"--config {path}: {exc}") from None
    profile = cfg.vehicle.radio_profile
    if not profile:
        raise ValueError(f"--radio {PROFILE}: {path} has no vehicle.radio_profile")
    return checked_profile(dict(profile), f"{path}: vehicle.radio_profile")


def cmd_latency_test(args: argparse.Namespace) -> int:
    from flyer.commands.common import install_signals, run_reporting_link_errors
    from flyer.link.mavlink import LinkError

    def usage(line: str) -> int:
        print(f"flyer latency-test: {line}", file=sys.stderr)
        return EXIT_USAGE

    try:
        spec = parse_link(args.link)
    except ValueError as exc:
        return usage(f"--link: {exc}")
    try:
        rates = parse_rates(args.rates)
    except ValueError as exc:
        return usage(f"--rates: {exc}")
    if args.count is not None and not 1 <= args.count <= 1_000_000:
        return usage(f"--count: must be 1..1000000, got {args.count}")
    if not (math.isfinite(args.seconds) and 0 < args.seconds <= 3600):
        return usage(f"--seconds: must be in (0, 3600], got {args.seconds:g}")
    if not (math.isfinite(args.warmup) and 0 <= args.warmup <= 600):
        return usage(f"--warmup: must be in [0, 600] s, got {args.warmup:g}")
    reply = args.reply_size
    if spec.kind == "serial" and reply == DEFAULT_REPLY_SIZE and not args.reply_size_given:
        reply = 0  # a loopback plug can only echo
    if reply and not FEEDBACK_MIN_SIZE <= reply <= MAX_SIZE:
        return usage(f"--reply-size: 0 (echo) or {FEEDBACK_MIN_SIZE}..{MAX_SIZE} bytes, "
                     f"got {reply}")
    if spec.kind == "serial" and reply:
        return usage("--reply-size: a loopback plug can only echo: give --reply-size 0")
    low = COMMAND_MIN_SIZE if reply else MIN_SIZE
    if not low <= args.size <= MAX_SIZE:
        return usage(f"--size: must be {low}..{MAX_SIZE} bytes, got {args.size}")
    try:
        devices = _devices(args, spec, reply)
    except ValueError as exc:
        text = str(exc)
        return usage(text if text.startswith("--") else f"radio: {text}")
    pyplot = None
    if args.plot is not None:
        try:
            import matplotlib

            matplotlib.use("Agg")
            from matplotlib import pyplot
        except ImportError:
            return usage("--plot needs matplotlib: pip install 'flyer[plot]' "
                         "(or drop --plot; --json and --csv need nothing)")
    for flag, path in (("--json", args.json), ("--csv", args.csv), ("--plot", args.plot)):
        if path is not None:
            problem = _unwritable(path)
            if problem:
                return usage(f"{flag} {path}: {problem}")
    plan = SweepPlan(rates, args.size, reply, args.seconds, args.warmup, args.count)

    def progress(line: str) -> None:
        print(line, file=sys.stderr, flush=True)

    async def main() -> dict[str, Any]:
        stop = asyncio.Event()
        install_signals(stop)
        started_s = time.monotonic()
        async with asyncio.TaskGroup() as tg:  # the devices side by side, each its own relay
            tasks = [tg.create_task(run_sweep(spec, plan, params, name=name, label=label,
                                              progress=progress, stop=stop))
                     for name, params, label in devices]  # fmt: skip
        return {"duration_s": round(time.monotonic() - started_s, 2), "paper": PAPER,
                "devices": [t.result() for t in tasks]}  # fmt: skip

    names = ", ".join(n for n, _, _ in devices if n) or str(spec)
    progress(f"flyer latency-test: {len(rates)} frequencies over {names} "
             f"({'side by side, ' if len(devices) > 1 else ''}about {plan.expected_s():.0f} s)")
    result = run_reporting_link_errors(main, LinkError, "flyer latency-test")
    if result is None:
        return EXIT_USAGE
    print(table(result))
    try:
        if args.json is not None:
            args.json.write_text(json.dumps(result, indent=2) + "\n")
        if args.csv is not None:
            write_csv(result, args.csv)
        if args.plot is not None:
            write_plot(result, args.plot, pyplot)
    except OSError as exc:
        print(f"flyer latency-test: cannot write: {exc.strerror or exc}", file=sys.stderr)
        return EXIT_ERROR
    silent = _silent_links(result)
    if silent:
        print(f"flyer latency-test: nothing came back over {', '.join(silent)} at any "
              f"frequency ({nothing_back_hint(spec)})", file=sys.stderr)
        return EXIT_ERROR
    return EXIT_OK


def _silent_links(result: dict[str, Any]) -> list[str]:
    """The devices that answered nothing at every frequency run: nothing was measured."""
    return [dev["name"] for dev in result["devices"]
            if dev["rows"] and all(row.get("nothing_back") for row in dev["rows"])]  # fmt: skip


def _unwritable(path: Path) -> str | None:
    if path.is_dir():
        return "is a directory"
    parent = path.parent if str(path.parent) else Path(".")
    if not parent.is_dir():
        return "no such directory"
    return None


class _ReplySize(argparse.Action):
    def __call__(self, parser: Any, namespace: Any, values: Any, option: Any = None) -> None:
        namespace.reply_size = values
        namespace.reply_size_given = True


def register(sub: Any) -> None:
    from flyer.latency.devices import DEVICES, PROFILE, SIK_PREFIX

    p = sub.add_parser(
        "latency-test",
        help="measure round trip and loss against emission frequency (the paper's Fig. 11)",
        description="Send stamped commands at each frequency over a link whose far end "
                    "answers with feedback at the same rate (or echoes); report loss and "
                    "round trip per frequency.",
        epilog="exit status: 0 measured; 1 nothing came back over a link at any frequency "
               "(the results are still printed and written, their losses unknown), or a "
               "result file could not be written; 2 a mistake in the command (one line "
               "on stderr, before anything is sent)",
    )
    p.add_argument("--link", default="loopback-radio",
                   help="loopback-radio (default: emulated radios, see --radio), "
                        "serial:DEVICE:BAUD (a radio with a loopback plug at the far end) or "
                        "udp:HOST:PORT (flyer echo at the far end)")
    p.add_argument("--radio", default=None, metavar="NAME,NAME,...",
                   help=f"emulated devices, swept side by side: {', '.join(DEVICES)}; "
                        f"{SIK_PREFIX}NAME=VALUE,... (SiK's S parameters on two stock radios, "
                        "SERIAL_SPEED the ground's only, e.g. "
                        f"{SIK_PREFIX}AIR_SPEED=250,MAX_WINDOW=8,SERIAL_SPEED=115); {PROFILE} "
                        "(the --config's vehicle.radio_profile). Default sik")
    p.add_argument("--config", type=Path, default=None, metavar="FILE",
                   help=f"with --radio {PROFILE}: the config whose vehicle.radio_profile to "
                        "emulate")
    p.add_argument("--rates", default=DEFAULT_RATES, metavar="HZ,HZ,...",
                   help=f"emission frequencies (default {DEFAULT_RATES})")
    p.add_argument("--seconds", type=float, default=DEFAULT_SECONDS, metavar="S",
                   help=f"steady state a frequency (default {DEFAULT_SECONDS:g})")
    p.add_argument("--warmup", type=float, default=DEFAULT_WARMUP_S, metavar="S",
                   help=f"warm-up a frequency, not counted (default {DEFAULT_WARMUP_S:g})")
    p.add_argument("--count", type=int, default=None, metavar="N",
                   help="steady-state commands a frequency (instead of --seconds)")
    p.add_argument("--size", type=int, default=21, metavar="BYTES",
                   help=f"command size: {COMMAND_MIN_SIZE}..{MAX_SIZE} with feedback (the "
                        f"default), {MIN_SIZE}..{MAX_SIZE} with --reply-size 0 (a command "
                        "asking for feedback carries its rate and reply size); default 21, "
                        "the paper's")
    p.add_argument("--reply-size", type=int, default=DEFAULT_REPLY_SIZE, metavar="BYTES",
                   action=_ReplySize,
                   help=f"feedback size, sent by the far end at the command rate (default "
                        f"{DEFAULT_REPLY_SIZE}, the paper's; 0: echo each command; serial "
                        "links echo)")
    p.set_defaults(reply_size_given=False)
    p.add_argument("--json", type=Path, default=None, metavar="FILE", help="write the result")
    p.add_argument("--csv", type=Path, default=None, metavar="FILE", help="one row per frequency")
    p.add_argument("--plot", type=Path, default=None, metavar="FILE.png",
                   help="round trip and loss against frequency (needs flyer[plot])")
    radio = p.add_argument_group("emulated radios (--link loopback-radio; each device's "
                                 "published defaults unless given)")
    for flag, name, kind, text in RADIO_FLAGS:
        radio.add_argument(flag, dest=name, type=kind, default=None, help=text)
    radio.add_argument("--ecc", action="store_true",
                       help="SiK: error correction (halves the air rate); default off")
    p.set_defaults(handler=cmd_latency_test)
