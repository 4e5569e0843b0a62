"""An emulated SiK pair on real file descriptors: the ground radio on a pseudo-terminal
(what a ground station opens as `serial:/dev/...:57600`), the air radio on UDP towards
the simulated vehicle's port (its TELEM port). The radios are flyer.latency.sik_pair.

- **The serial line**: the pty carries the bytes; the model gives them the line's time
  at the ground radio's SERIAL_SPEED. A host that opened the port at another baud than
  the radio runs gets what a UART gets at the wrong rate: its bytes reach the radio as
  noise (no "+++", no command), and the radio's bytes reach it garbled (no "OK", no
  MAVLink frame). The host's baud is read from the pty's own termios.
- **The flash** of both radios can live in a JSON file (`state_path`): read at start,
  written after every AT&W, so settings survive a restart of the emulator as they
  survive a power cycle of a radio.
- **The air radio's serial line** to the vehicle is checked the same way when
  `air_host_baud` is given (the simulated vehicle's TELEM port rate, its SERIAL1_BAUD at
  boot): the two must run the same baud, or each reads noise from the other.
- `set_air_in_range(False)` takes the air radio out of reach (powered off, too far);
  `on_save(end)` is called after a radio saved, `on_host_write(data)` with what the host
  writes (a test's hooks for a fault in the middle of a change).

Nothing here reads a clock but `time.monotonic()` once per event; the radios run on the
times they are given.
"""

from __future__ import annotations

import asyncio
import contextlib
import json
import math
import os
import termios
import time
import tty
from collections.abc import Callable
from pathlib import Path
from typing import Any

import structlog

from flyer.latency.pair import AIR, GROUND
from flyer.latency.radio import wait_started
from flyer.latency.sik_firmware import MASTER, OLDER, FirmwareVersion
from flyer.latency.sik_pair import SikPair

log = structlog.get_logger("flyer.sik")

FIRMWARES = {"2.2": MASTER, "1.9": OLDER}
_BAUDS = {getattr(termios, f"B{b}"): b for b in (
    1200, 2400, 4800, 9600, 19200, 38400, 57600, 115200, 230400) if hasattr(termios, f"B{b}")}
PTY_READ_BYTES = 4096


def load_state(path: Path | None) -> dict[str, dict[str, int]]:
    """The radios' flash from `path` ({} when there is none, or it is not ours)."""
    if path is None or not path.exists():
        return {}
    try:
        data = json.loads(path.read_text())
        return {end: {str(k): int(v) for k, v in data[end].items()}
                for end in ("ground", "air") if isinstance(data.get(end), dict)}  # fmt: skip
    except (OSError, ValueError, TypeError, AttributeError) as exc:
        log.warning("radio flash file unreadable: starting from the firmware's defaults",
                    path=str(path), error=str(exc))  # fmt: skip
        return {}


class LinkPathError(Exception):
    """The ground radio's PATH cannot be linked: one line for the person."""


# where a pseudo-terminal's slave lives (Linux, macOS): a link there is a stale one of ours
PTY_PREFIXES = ("/dev/pts/", "/dev/ttys")


def link_path_problem(path: Path) -> str | None:
    """Why `path` cannot become the link to the ground radio's pty (None: it can). Only a
    symlink to a pty (an earlier run's, left stale) is replaced: anything else at PATH is
    someone's file or a device, never deleted."""
    if path.is_symlink():
        target = os.readlink(path)
        if target.startswith(PTY_PREFIXES):
            return None
        return (f"{path} is a symlink to {target}, not to a pseudo-terminal: flyer replaces "
                "only its own stale links; remove it, or give another PATH")
    if path.exists():
        kind = "a directory" if path.is_dir() else (
            "a regular file" if path.is_file() else "a device or other special file")
        return (f"{path} exists and is {kind}: flyer makes the link only where nothing is, "
                "or over a stale link of its own; give another PATH, e.g. /tmp/flyer-sik")
    parent = path.parent
    if not parent.is_dir():
        return f"{parent} is not a directory: the link {path} cannot be made there"
    if not os.access(parent, os.W_OK | os.X_OK):
        return f"{parent} is not writable: the link {path} cannot be made there"
    return None


def place_link(path: Path, pty_path: str) -> None:
    """`path` -> `pty_path`, replacing only a stale pty link; LinkPathError otherwise."""
    if problem := link_path_problem(path):
        raise LinkPathError(problem)
    try:
        with contextlib.suppress(FileNotFoundError):
            if path.is_symlink():
                path.unlink()
        path.symlink_to(pty_path)
    except OSError as exc:  # a race with another program at PATH, a read-only disk
        raise LinkPathError(f"cannot link {path} to {pty_path} "
                            f"({exc.strerror or exc})") from exc


def _points_at(path: Path, target: str) -> bool:
    try:
        return os.readlink(path) == target
    except OSError:
        return False


def garble(data: bytes) -> bytes:
    """What a UART at the wrong baud reads: framing errors, other bytes (none is '+')."""
    return bytes(((b * 37 + 11) & 0xFF) | 0x80 for b in data)


class SikRadioEmulator:
    """Ground radio on a pty; the air radio's serial port is a UDP port on loopback
    (`air_port`, 0: any; see `air_port` once ready) that the vehicle sends to (its udpout
    link, as an autopilot writes to its TELEM UART from boot) and that answers it."""

    def __init__(
        self,
        *,
        air_host: str = "127.0.0.1",
        air_port: int = 0,
        link_path: Path | None = None,
        state_path: Path | None = None,
        version: FirmwareVersion = MASTER,
        jitter_ms: float = 2.0,
        loss_pct: float = 0.0,
        seed: int = 0,
    ) -> None:
        self.air_host, self._air_port = air_host, air_port
        self._vehicle: Any = None  # the address the vehicle writes from
        self.link_path = link_path
        self.state_path = state_path
        self.version = version
        self.options = {"jitter_ms": jitter_ms, "loss_pct": loss_pct, "seed": seed}
        self.pair: SikPair | None = None
        self.pty_path = ""
        self.ready = asyncio.Event()
        self.on_save: Callable[[int], None] | None = None
        self.on_host_write: Callable[[bytes], None] | None = None  # a test's fault hook
        # the baud the vehicle's TELEM port runs at (None: whatever the air radio runs)
        self.air_host_baud: Callable[[], int] | None = None
        self.garbled_air = 0  # vehicle writes the air radio could not read (wrong baud)
        self.task: asyncio.Task[None] | None = None  # set by start_emulator
        self.garbled_in = 0  # host writes the radio could not read (wrong baud)
        self.pty_dropped = 0  # bytes for a host that does not read (the pty is full)
        self._master = -1
        self._slave = -1
        self._air: Any = None
        self._timer: asyncio.TimerHandle | None = None
        self._timer_at_s = math.inf
        self._saves = [0, 0]
        self._loop: asyncio.AbstractEventLoop | None = None

    # ------------------------------------------------------------ running
    async def run(self) -> None:
        from flyer.latency.stamped import StampedSocket

        loop = self._loop = asyncio.get_running_loop()
        flash = load_state(self.state_path)
        self.pair = SikPair(flash.get("ground"), flash.get("air"), version=self.version,
                            start_s=time.monotonic(), **self.options)  # fmt: skip
        self._master, self._slave = os.openpty()
        try:
            tty.setraw(self._slave)  # no echo, no CR/LF rewriting before a host opens it
            os.set_blocking(self._master, False)
            self.pty_path = os.ttyname(self._slave)
            if self.link_path is not None:
                place_link(self.link_path, self.pty_path)
            self._air = StampedSocket(loop, local=(self.air_host, self._air_port),
                                      on_readable=self._pump)  # fmt: skip
            loop.add_reader(self._master, self._on_pty)
            self.ready.set()
            self._pump()
            await asyncio.Event().wait()
        finally:
            self.ready.clear()
            if self._timer is not None:
                self._timer.cancel()
            with contextlib.suppress(Exception):
                loop.remove_reader(self._master)
            if self._air is not None:
                self._air.close()
            for fd in (self._master, self._slave):
                with contextlib.suppress(OSError):
                    os.close(fd)
            if self.link_path is not None and _points_at(self.link_path, self.pty_path):
                with contextlib.suppress(OSError):  # ours still: not one re-pointed since
                    self.link_path.unlink()

    @property
    def air_port(self) -> int:
        return 0 if self._air is None else self._air.port

    def set_air_in_range(self, in_range: bool) -> None:
        assert self.pair is not None
        self.pair.set_air_in_range(in_range, time.monotonic())
        self._pump()

    def host_baud(self) -> int:
        """The baud the host opened the pty at (0: unknown)."""
        try:
            return _BAUDS.get(termios.tcgetattr(self._master)[5], 0)
        except termios.error:
            return 0

    def stats(self) -> dict[str, Any]:
        pair = self.pair
        if pair is None:
            return {}
        c = pair.counters
        out: dict[str, Any] = {
            "link": pair.describe_link(), "links": c.links,
            "dropped_no_link": list(c.dropped_no_link),
            "dropped_command_mode": list(c.dropped_command_mode),
            "remote_commands": c.remote_commands,
            "remote_commands_lost": c.remote_commands_lost,
            "radio_status": c.radio_status, "garbled_in": self.garbled_in,
            "garbled_air": self.garbled_air,
            "pty_dropped_bytes": self.pty_dropped,
        }  # fmt: skip
        if pair.model is not None:
            out["ground_to_air"] = pair.model.stats[GROUND].as_dict()
            out["air_to_ground"] = pair.model.stats[AIR].as_dict()
        return out

    # ------------------------------------------------------------ plumbing
    def _baud_ok(self) -> bool:
        assert self.pair is not None
        host = self.host_baud()
        return host == 0 or host == self.pair.radios[GROUND].running_baud()

    def _air_baud_ok(self) -> bool:
        """The air radio's SERIAL_SPEED and the vehicle's TELEM port agree (a UART pair at
        two rates reads noise both ways, as the ground's pty does)."""
        assert self.pair is not None
        if self.air_host_baud is None:
            return True
        host = self.air_host_baud()
        return host == 0 or host == self.pair.radios[AIR].running_baud()

    def _on_pty(self) -> None:
        pair = self.pair
        if pair is None:
            return
        try:
            data = os.read(self._master, PTY_READ_BYTES)
        except (BlockingIOError, InterruptedError):
            return
        except OSError:
            return  # EIO: no host has the port open
        if not data:
            return
        now_s = time.monotonic()
        if self.on_host_write is not None:
            self.on_host_write(data)
        if not self._baud_ok() and not pair.radios[GROUND].booting:
            self.garbled_in += 1
            data = garble(data)  # noise: resets the "+++" guard, runs no command
        pair.host_write(GROUND, data, now_s)
        self._pump()

    def _pump(self) -> None:
        pair, loop = self.pair, self._loop
        if pair is None or loop is None:
            return
        if self._air is not None:
            air_ok = self._air_baud_ok()
            for t_s, data, addr in self._air.drain():
                if data:
                    self._vehicle = addr
                    if not air_ok:
                        self.garbled_air += 1
                        data = garble(data)
                    pair.host_write(AIR, data, t_s)
        now_s = time.monotonic()
        for out in pair.advance(now_s):
            if out.end == GROUND:
                self._write_pty(out.data if self._baud_ok() else garble(out.data))
            elif self._air is not None and self._vehicle is not None:
                self._air.sendto(out.data if self._air_baud_ok() else garble(out.data),
                                 self._vehicle)  # fmt: skip
        self._persist()
        due_s = pair.next_event_s()
        if due_s < self._timer_at_s or self._timer is None:
            if self._timer is not None:
                self._timer.cancel()
            self._timer, self._timer_at_s = None, math.inf
            if math.isfinite(due_s):
                self._timer_at_s = due_s
                self._timer = loop.call_later(max(0.0, due_s - now_s), self._on_timer)

    def _on_timer(self) -> None:
        self._timer, self._timer_at_s = None, math.inf
        self._pump()

    def _write_pty(self, data: bytes) -> None:
        try:
            n = os.write(self._master, data)
        except (BlockingIOError, InterruptedError):
            n = 0
        except OSError:
            n = 0
        self.pty_dropped += len(data) - n

    def _persist(self) -> None:
        pair = self.pair
        assert pair is not None
        saves = [pair.radios[GROUND].saves, pair.radios[AIR].saves]
        if saves == self._saves:
            return
        changed = [end for end in (GROUND, AIR) if saves[end] != self._saves[end]]
        self._saves = saves
        if self.state_path is not None:
            tmp = self.state_path.with_suffix(self.state_path.suffix + ".tmp")
            tmp.write_text(json.dumps({**pair.saved_tables(),
                                       "firmware": self.version.version}, indent=1))  # fmt: skip
            os.replace(tmp, self.state_path)
        if self.on_save is not None:
            for end in changed:
                self.on_save(end)


async def start_emulator(tg: asyncio.TaskGroup, **options: Any) -> SikRadioEmulator:
    """Create a SikRadioEmulator in `tg`, wait until its pty is open, return it."""
    emu = SikRadioEmulator(**options)
    emu.task = tg.create_task(emu.run(), name="sik-radio")
    await wait_started(emu.task, emu.ready)
    return emu
