"""Pages watching flyer's view, in their own process: `--kind ws` (WebSocket clients that
read every frame: flyer's own cost of serving) or `--kind chromium` (real pages in Debian's
headless chromium: pilot, operator, pilot; the browser's load on the machine included).

Prints one JSON line when every page has frames, then waits for EOF on stdin and prints
what each page got.
"""

from __future__ import annotations

import argparse
import asyncio
import json
import sys
import threading
from typing import Any


async def _ws(port: int, n: int) -> dict[str, Any]:
    import aiohttp

    counts = [0] * n
    ready = asyncio.Event()
    stop = asyncio.Event()

    async def client(i: int, http: aiohttp.ClientSession) -> None:
        async with http.ws_connect(f"http://127.0.0.1:{port}/ws") as ws:
            async for msg in ws:
                if msg.type != aiohttp.WSMsgType.TEXT:
                    break
                json.loads(msg.data)  # a page parses every frame
                counts[i] += 1
                if all(c > 3 for c in counts):
                    ready.set()
                if stop.is_set():
                    break

    loop = asyncio.get_running_loop()
    threading.Thread(target=lambda: (sys.stdin.read(), loop.call_soon_threadsafe(stop.set)),
                     daemon=True).start()  # fmt: skip
    async with aiohttp.ClientSession() as http:
        tasks = [asyncio.create_task(client(i, http)) for i in range(n)]
        await asyncio.wait_for(ready.wait(), 20)
        print(json.dumps({"ready": True}), flush=True)
        await stop.wait()
        for t in tasks:
            t.cancel()
        await asyncio.gather(*tasks, return_exceptions=True)
    return {"kind": "ws", "frames": counts}


def _chromium(port: int, n: int) -> dict[str, Any]:
    import shutil

    from playwright.sync_api import sync_playwright

    path = shutil.which("chromium")
    if path is None:
        raise SystemExit("no chromium")
    args = ["--use-angle=swiftshader", "--enable-unsafe-swiftshader", "--ignore-gpu-blocklist"]
    with sync_playwright() as pw:
        browser = pw.chromium.launch(executable_path=path, headless=True, args=args)
        ctx = browser.new_context(viewport={"width": 1280, "height": 720})
        pages = []
        for i in range(n):
            page = ctx.new_page()
            page.goto(f"http://127.0.0.1:{port}/{'operator' if i % 2 else 'pilot'}")
            pages.append(page)
        for page in pages:
            page.wait_for_function("window.flyerView && window.flyerView.frames > 3",
                                   timeout=20_000)
        print(json.dumps({"ready": True}), flush=True)
        sys.stdin.read()
        frames = [p.evaluate("window.flyerView.frames") for p in pages]
        browser.close()
    return {"kind": "chromium", "frames": frames}


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--port", type=int, required=True)
    ap.add_argument("--n", type=int, default=3)
    ap.add_argument("--kind", choices=("ws", "chromium"), default="ws")
    ap.add_argument("--nice", type=int, default=0, help="lower this process's priority "
                    "(and the browser's: its children inherit it)")
    a = ap.parse_args()
    import os

    # Started by a daemon under --realtime, this process would inherit SCHED_FIFO: the
    # pages are the rig's browser, which runs at the normal policy.
    if hasattr(os, "sched_setscheduler") and os.sched_getscheduler(0) != os.SCHED_OTHER:
        os.sched_setscheduler(0, os.SCHED_OTHER, os.sched_param(0))
    if a.nice:
        os.nice(a.nice)
    out = asyncio.run(_ws(a.port, a.n)) if a.kind == "ws" else _chromium(a.port, a.n)
    print(json.dumps(out), flush=True)


if __name__ == "__main__":
    main()
