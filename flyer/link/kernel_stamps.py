"""The kernel's arrival time of each UDP datagram (SO_TIMESTAMPNS), as the monotonic clock.

Used by the vehicle link when the tick reads it (flyer.link.mavlink) and by the emulated
radio's sockets (flyer.latency.stamped): a datagram read late keeps when it arrived.

Python does not name the option; 35 is Linux's asm-generic value (x86, arm, riscv:
SO_TIMESTAMPNS_OLD, a timespec of two native longs, 32-bit ones included). Other CPUs
(mips, sparc, parisc, alpha, powerpc) number it otherwise, so there it is not asked.
"""

from __future__ import annotations

import platform
import socket
import struct
import sys
import time

SO_TIMESTAMPNS: int | None = getattr(socket, "SO_TIMESTAMPNS", None)
if SO_TIMESTAMPNS is None and sys.platform.startswith("linux") and platform.machine() in (
        "x86_64", "aarch64", "armv7l", "armv6l", "i686", "riscv64"):  # fmt: skip
    SO_TIMESTAMPNS = 35
_TIMESPEC = struct.Struct("@ll")  # struct timespec: two native longs


def enable(sock: socket.socket) -> bool:
    """Ask the kernel to stamp this socket's datagrams; whether it took."""
    if SO_TIMESTAMPNS is None:
        return False
    try:
        sock.setsockopt(socket.SOL_SOCKET, SO_TIMESTAMPNS, 1)
    except OSError:
        return False
    return True


def realtime_offset_ns() -> int:
    """CLOCK_REALTIME minus CLOCK_MONOTONIC now (ns)."""
    return time.time_ns() - time.monotonic_ns()


def arrival_s(ancillary: list[tuple[int, int, bytes]], offset_ns: int) -> float | None:
    """The stamp among recvmsg's ancillary data, as monotonic seconds; None if none came."""
    for level, kind, raw in ancillary:
        if level == socket.SOL_SOCKET and kind == SO_TIMESTAMPNS and len(raw) >= _TIMESPEC.size:
            sec, nsec = _TIMESPEC.unpack_from(raw)
            return (sec * 1_000_000_000 + nsec - offset_ns) / 1e9
    return None

