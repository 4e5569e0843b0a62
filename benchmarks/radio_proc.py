"""The emulated SiK radio pair (flyer.latency.radio.RadioRelay) in its own process, for
the bench: flyer -> ground radio -> air -> air radio -> the vehicle's port, and back.

    python -m benchmarks.radio_proc CONFIG VEHICLE_PORT

The radio's parameters are CONFIG's `sim.radio` (as `flyer run` takes them with
`sim.radio.enabled`). Prints one JSON line with the ground radio's port once it listens,
runs until stdin closes, then prints the radio's counters (what it carried and dropped).
Its own process, so flyer's CPU is flyer's alone and the relay's timers do not share
flyer's loop (inside flyer, as `vehicle.link: sim` runs it, they would). It runs on
asyncio's own loop, whose `time()` is time.monotonic() to the nanosecond (uvloop's
counts whole milliseconds), the clock of the kernel's arrival stamps it offers.
"""

from __future__ import annotations

import asyncio
import json
import sys

from flyer.config import load_config
from flyer.latency.radio import RadioParams, RadioRelay
from flyer.link import runtime


async def _main(config: str, vehicle_port: int) -> None:
    cfg = load_config(config)
    relay = RadioRelay(RadioParams.from_config(cfg.sim.radio),
                       air_peer=("127.0.0.1", vehicle_port))  # fmt: skip
    task = asyncio.create_task(relay.run())
    ready = asyncio.ensure_future(relay.ready.wait())
    await asyncio.wait({ready, task}, return_when=asyncio.FIRST_COMPLETED)
    if task.done():
        task.result()  # why it could not start
    print(json.dumps({"port": relay.ground_port}), flush=True)
    eof = asyncio.ensure_future(asyncio.get_running_loop().run_in_executor(None, sys.stdin.read))
    await asyncio.wait({eof, task}, return_when=asyncio.FIRST_COMPLETED)
    stats = relay.stats()
    task.cancel()
    try:
        await task
    except asyncio.CancelledError:
        pass
    print(json.dumps(stats, default=str), flush=True)


if __name__ == "__main__":
    from flyer import logs

    logs.configure("warning", False)
    runtime.run(lambda: _main(sys.argv[1], int(sys.argv[2])), "asyncio")
