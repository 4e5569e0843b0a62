"""The fake Birdly, head IMU and platform in their own process (the rig's hardware).

Prints one JSON line with the ptys' paths, runs until stdin closes, then prints the
fakes' counters. The pilot sees no vehicle here, so it holds its hands level: the bytes,
the decoding and the tick's work are the same as on a flight.

    python -m benchmarks.devices_proc CONFIG [--hands switch] [--head switch] [--switch-s S]

`--hands switch` (issue 22): the fake Birdly's hands jump between two positions every
`--switch-s` (0.5 s on average, each interval 0.8-1.2 x it, seeded) instead of holding
level, both a right turn (roll 10 and 25 deg) so the vehicle circles inside the fence;
`--head switch`: the head IMU's `#YPR` lines jump between two poses (yaw 15 deg left
and right, pitch -5 and +5 deg) as often, a quarter of S after the hands (the same
seeded intervals), so the gimbal's two causes (the velocity command and the head) do
not change together. Each change is stamped at the write of its first frame or line
(`hand_switches`, `head_switches`: [monotonic s, position 0/1]); each paddle frame
written is stamped with its sequence number (`paddle_writes`).
"""

from __future__ import annotations

import argparse
import asyncio
import json
import random
import sys
import time
from typing import Any

from flyer.config import config_from_data
from flyer.devices.protocols import encode_ypr_line
from flyer.devices.simulated import HEAD_ZERO_YAW_DEG, SimulatedRig

# the two hand positions (left, right deg: roll right 10 and 25 deg, pitch level) and
# head poses (yaw, pitch, roll deg)
HAND_POSITIONS = ((10.0, -10.0), (25.0, -25.0))
HEAD_POSES = ((-15.0, -5.0, 0.0), (15.0, 5.0, 0.0))


class Switching:
    """Position 0 or 1, changing every `period_s` on average (0.8-1.2 x, seeded: a fixed
    period would meet the 30 Hz tick and the 50 Hz frames at the same phase at every
    change, and a run would measure one phase), the first from `t0_s + offset_s`; each
    change stamped (monotonic s, the new position) where its first frame is written."""

    def __init__(self, period_s: float, offset_s: float = 0.0, seed: int = 22) -> None:
        self.period_s = period_s
        self._rng = random.Random(seed)
        self._position = 0
        self._next_s = time.monotonic() + offset_s + period_s
        self.current = -1
        self.switches: list[tuple[float, int]] = []

    def position(self, now_s: float) -> int:
        while now_s >= self._next_s:  # asked with rising times, by one writer
            self._position ^= 1
            self._next_s += self.period_s * self._rng.uniform(0.8, 1.2)
        return self._position

    def written(self, position: int, t_s: float) -> None:
        if position != self.current:
            if self.current >= 0:  # the first write is a start, not a change
                self.switches.append((t_s, position))
            self.current = position


def _stamp_paddle_writes(rig: SimulatedRig, hands: Switching | None) -> list[tuple[int, float]]:
    """(sequence number, monotonic s) of each paddle frame written to the pty: with the
    frame a setpoint used (benchmarks.flyer_proc), a paddle sample's latency to the
    setpoint across the two processes (one CLOCK_MONOTONIC on Linux). With `hands`, the
    frame's position too: a change is stamped at its first frame's write."""
    writes: list[tuple[int, float]] = []
    fake = getattr(rig, "paddles", None)
    if fake is None:
        return writes
    pty_write = fake.pty.write

    def write(data: bytes) -> bool:
        t_s = time.monotonic()  # before the write: flyer may read it before we stamp after
        ok = bool(pty_write(data))
        if ok and len(data) >= 4 and data[0] == 0xA5 and data[1] == 0x5A:  # frame v1
            writes.append((data[3], t_s))
            if hands is not None:
                hands.written(hands.position(t_s), t_s)
        return ok

    fake.pty.write = write
    return writes


def _switch_head(rig: SimulatedRig, head: Switching) -> None:
    """The fake IMU's lines: one of two poses, changing every period (its own writer)."""
    fake = rig.ahrs
    if fake is None:
        return

    def step(now_s: float) -> None:
        position = head.position(now_s)
        yaw, pitch, roll = HEAD_POSES[position]
        line = encode_ypr_line(yaw + HEAD_ZERO_YAW_DEG, pitch, roll)
        t_s = time.monotonic()  # before the write, as the paddles'
        if fake.pty.write(line):
            fake.lines_out += 1
            head.written(position, t_s)

    fake._step = step  # type: ignore[method-assign]


async def _main(args: argparse.Namespace) -> None:
    import yaml

    with open(args.config) as f:
        data = yaml.safe_load(f)
    data["inputs"]["paddles"]["serial"]["device"] = "sim"
    data["inputs"]["head"]["serial"]["device"] = "sim"
    data["feedback"]["platform"]["serial"]["device"] = "sim"
    hands = Switching(args.switch_s) if args.hands == "switch" else None
    head = Switching(args.switch_s, args.switch_s / 4) if args.head == "switch" else None

    def hand_position(now_s: float) -> tuple[float, float]:
        assert hands is not None
        return HAND_POSITIONS[hands.position(now_s)]

    rig = SimulatedRig(config_from_data(data), lambda _t: None,
                       paddle_hands=hand_position if hands is not None else None)  # fmt: skip
    writes = _stamp_paddle_writes(rig, hands)
    if head is not None:
        _switch_head(rig, head)
    paths = {role: rig.path(role) for role in ("paddles", "head", "platform")}
    print(json.dumps(paths), flush=True)
    loop = asyncio.get_running_loop()
    eof = loop.run_in_executor(None, sys.stdin.read)
    task = asyncio.create_task(rig.run())
    await eof
    task.cancel()
    try:
        await task
    except asyncio.CancelledError:
        pass
    out: dict[str, Any] = {**rig.stats(), "paddle_writes": writes}
    if hands is not None:
        out["hand_switches"] = hands.switches
    if head is not None:
        out["head_switches"] = head.switches
    print(json.dumps(out, default=str), flush=True)
    rig.close()


if __name__ == "__main__":
    import structlog

    structlog.configure(logger_factory=structlog.PrintLoggerFactory(sys.stderr))
    ap = argparse.ArgumentParser()
    ap.add_argument("config")
    ap.add_argument("--hands", choices=("level", "switch"), default="level")
    ap.add_argument("--head", choices=("moving", "switch"), default="moving")
    ap.add_argument("--switch-s", type=float, default=0.5)
    asyncio.run(_main(ap.parse_args()))
