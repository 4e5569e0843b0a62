"""The fake Birdly, head IMU and platform in their own process (the rig's hardware).

Prints one JSON line with the ptys' paths, runs until stdin closes, then prints the
fakes' counters. The pilot sees no vehicle here, so it holds its hands level: the bytes,
the decoding and the tick's work are the same as on a flight.
"""

from __future__ import annotations

import asyncio
import json
import sys
import time

from flyer.config import config_from_data
from flyer.devices.simulated import SimulatedRig


def _stamp_paddle_writes(rig: SimulatedRig) -> list[tuple[int, float]]:
    """(sequence number, monotonic s) of each paddle frame written to the pty: with the
    frame a setpoint used (benchmarks.flyer_proc), a paddle sample's latency to the
    setpoint across the two processes (one CLOCK_MONOTONIC on Linux)."""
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
        return ok

    fake.pty.write = write
    return writes


async def _main(path: str) -> None:
    import yaml

    with open(path) as f:
        data = yaml.safe_load(f)
    data["inputs"]["paddles"]["serial"]["device"] = "sim"
    data["inputs"]["head"]["serial"]["device"] = "sim"
    data["feedback"]["platform"]["serial"]["device"] = "sim"
    rig = SimulatedRig(config_from_data(data), lambda _t: None)
    writes = _stamp_paddle_writes(rig)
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
    print(json.dumps({**rig.stats(), "paddle_writes": writes}, default=str), flush=True)
    rig.close()


if __name__ == "__main__":
    import structlog

    structlog.configure(logger_factory=structlog.PrintLoggerFactory(sys.stderr))
    asyncio.run(_main(sys.argv[1]))
