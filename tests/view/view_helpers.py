"""A real flight with its view, in a thread of its own, for a browser driven from the test.

The daemon runs `vehicle.link: sim` (the embedded vehicle, as `flyer run --config
configs/sim.yaml`) on its own asyncio loop in a thread, so the test can drive chromium
with playwright's synchronous API. Reads of the daemon's counters from the test thread
are plain attribute reads of ints and lists.
"""

from __future__ import annotations

import asyncio
import contextlib
import os
import shutil
import threading
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

import pytest

from flyer.config import Config
from flyer.daemon import Daemon

CHROMIUM_ARGS = [
    # headless, no GPU: WebGL through SwiftShader, which Chromium asks to be allowed
    "--use-angle=swiftshader", "--enable-unsafe-swiftshader", "--ignore-gpu-blocklist",
]


def chromium_path() -> str | None:
    """Debian's chromium (apt-get install chromium): never a browser playwright downloads."""
    for name in ("chromium", "chromium-browser"):
        path = shutil.which(name)
        if path:
            return path
    return None


def need_chromium() -> str:
    path = chromium_path()
    if path is None:
        if os.environ.get("CI"):
            pytest.fail("chromium is missing: .ci/run installs it (apt-get install chromium)")
        pytest.skip("no chromium here (apt-get install chromium)")
    return path


class ThreadFlight:
    """`Daemon(cfg)` with `attach(daemon)` (the view) on a loop in a thread."""

    def __init__(self, cfg: Config, attach: Callable[[Daemon], Any],
                 duration_s: float | None = None) -> None:  # fmt: skip
        self.cfg = cfg
        self._attach = attach
        self._duration_s = duration_s
        self.daemon: Daemon | None = None
        self.summary: dict[str, Any] | None = None
        self.error: BaseException | None = None
        self._loop: asyncio.AbstractEventLoop | None = None
        self._stop: asyncio.Event | None = None
        self._thread = threading.Thread(target=self._main, name="flight", daemon=True)

    def _main(self) -> None:
        async def run() -> None:
            self._loop = asyncio.get_running_loop()
            self._stop = asyncio.Event()
            self.daemon = Daemon(self.cfg)
            self._attach(self.daemon)
            self.summary = await self.daemon.run(self._stop, self._duration_s)

        try:
            asyncio.run(run())
        except BaseException as exc:  # surfaced in the test thread
            self.error = exc

    def start(self, timeout_s: float = 15.0) -> ThreadFlight:
        self._thread.start()
        self.until(lambda: self.daemon is not None and self.daemon.view is not None
                   and self.daemon.view.bound_port is not None, timeout_s, "the view serving")
        return self

    @property
    def url(self) -> str:
        assert self.daemon is not None and self.daemon.view is not None
        return f"http://127.0.0.1:{self.daemon.view.bound_port}/"

    def until(self, pred: Callable[[], bool], timeout_s: float, what: str) -> None:
        end = time.monotonic() + timeout_s
        while not pred():
            if self.error is not None:
                raise AssertionError(f"the flight failed before {what}") from self.error
            if not self._thread.is_alive() and self._thread.ident is not None:
                raise AssertionError(f"the flight ended before {what}")
            if time.monotonic() > end:
                raise AssertionError(f"{what} not within {timeout_s} s")
            time.sleep(0.05)

    def stop(self, timeout_s: float = 5.0) -> dict[str, Any]:
        if self._loop is not None and self._stop is not None:
            self._loop.call_soon_threadsafe(self._stop.set)
        self._thread.join(timeout_s)
        if self.error is not None:
            raise self.error
        assert self.summary is not None, "the flight did not stop"
        return self.summary

    @property
    def folder(self) -> Path:
        assert self.daemon is not None and self.daemon.recorder is not None
        assert self.daemon.recorder.folder is not None
        return Path(self.daemon.recorder.folder)


class ThreadServer:
    """A ViewServer on a loop in a thread (the replay's, with no daemon)."""

    def __init__(self, server: Any) -> None:
        self.server = server
        self._loop: asyncio.AbstractEventLoop | None = None
        self._task: asyncio.Task[None] | None = None
        self._thread = threading.Thread(target=self._main, name="view", daemon=True)

    def _main(self) -> None:
        async def run() -> None:
            self._loop = asyncio.get_running_loop()
            self._task = asyncio.current_task()
            await self.server.run()

        with contextlib.suppress(asyncio.CancelledError):
            asyncio.run(run())

    def start(self) -> ThreadServer:
        self._thread.start()
        end = time.monotonic() + 10
        while self.server.bound_port is None:
            assert time.monotonic() < end, "the replay server did not start"
            time.sleep(0.02)
        return self

    @property
    def url(self) -> str:
        return f"http://127.0.0.1:{self.server.bound_port}/"

    def stop(self) -> None:
        if self._loop is not None and self._task is not None:
            self._loop.call_soon_threadsafe(self._task.cancel)
        self._thread.join(5)
