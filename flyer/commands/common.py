"""What the sub-commands share: exit statuses, loading a config with its problems
reported, signal handling, and a link that cannot open as one line instead of a traceback."""

from __future__ import annotations

import asyncio
import os
import signal
import socket
import sys
from collections.abc import Callable, Coroutine
from pathlib import Path
from typing import Any

from flyer.config import Config, ConfigError, load_config

EXIT_OK, EXIT_ERROR, EXIT_USAGE = 0, 1, 2


def load_or_report(path: Path) -> Config | None:
    """The config, or None after printing each problem on its own line to stderr."""
    try:
        return load_config(path)
    except ConfigError as exc:
        for line in exc.problems:
            print(f"{path}: {line}" if not line.startswith(str(path)) else line, file=sys.stderr)
        return None


def output_file_problem(option: str, path: Path) -> str | None:
    """Why `option PATH` could not be written at the end, or None. Checked before anything
    starts (a flight that ends with its summary unwritable has flown for nothing) by
    opening it for appending, as a writer would, without changing it: a file this makes is
    removed again. A device or a FIFO (/dev/stdout) is only checked for write access."""
    where = f"{option} {path}: cannot write"
    try:
        if path.exists() and not path.is_file():
            if path.is_dir():
                return f"{where} (it is a directory)"
            return None if os.access(path, os.W_OK) else f"{where} (permission denied)"
        existed = path.exists()
        os.close(os.open(path, os.O_WRONLY | os.O_APPEND | os.O_CREAT, 0o644))
        if not existed:
            path.unlink()
    except OSError as exc:
        return f"{where} ({exc.strerror or exc})"
    return None


def duration_problem(option: str, value: float | None) -> str | None:
    """Why `option SECONDS` cannot bound a run, or None (None: no bound given). Zero,
    negative and NaN are refused: 0 once meant "forever" to one command and "at once" to
    another."""
    if value is None or value > 0:
        return None
    return f"{option}: must be a positive number of seconds, got {value:g}"


def install_signals(stop: asyncio.Event) -> None:
    loop = asyncio.get_running_loop()
    for sig in (signal.SIGINT, signal.SIGTERM):
        loop.add_signal_handler(sig, stop.set)


def _leaves(exc: BaseException) -> list[BaseException]:
    if isinstance(exc, BaseExceptionGroup):
        return [leaf for e in exc.exceptions for leaf in _leaves(e)]
    return [exc]


def run_reporting_link_errors(
    main: Callable[[], Coroutine[Any, Any, Any]],
    error: type[Exception] | tuple[type[Exception], ...], prog: str,
    loop: str | None = None,
) -> Any:
    """main() on `loop` (flyer.link.runtime: uvloop where installed); a link that cannot
    open becomes one line (returns None)."""
    from flyer.link import runtime

    failed: list[BaseException] = []
    result: Any = None
    try:
        result = runtime.run(main, loop)
    except* error as group:
        failed.extend(_leaves(group))  # a TaskGroup inside a TaskGroup nests its groups
    for exc in failed:
        print(f"{prog}: {exc}", file=sys.stderr)
    if failed:
        return None
    return True if result is None else result


def reserve_view_port(host: str, port: int) -> tuple[list[socket.socket], str | None]:
    """`--view HOST:PORT` bound and listening now, before anything starts (a simulator,
    a flight folder, the URLs printed): the sockets for the view's server to serve on
    (`ViewServer.serve_on`), so nothing can take the port between this check and the
    serving (a check that bound and closed, then the server's own bind, raced: another
    program could take the port in between, found only once the flight had started), or
    why it cannot listen. SO_REUSEADDR as aiohttp's own bind: another listener refuses it,
    a closed one's TIME_WAIT does not. Port 0 is any free port: nothing held, the server
    picks it."""
    where = f"--view {host}:{port}: cannot listen"
    if port == 0:
        return [], None
    try:
        infos = socket.getaddrinfo(host, port, type=socket.SOCK_STREAM,
                                   flags=socket.AI_PASSIVE)
    except (OSError, UnicodeError) as exc:
        return [], f"{where} ({getattr(exc, 'strerror', None) or exc})"
    held: list[socket.socket] = []
    for family, kind, proto, _name, addr in infos:
        sock = socket.socket(family, kind, proto)
        held.append(sock)
        try:
            sock.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)
            if family == socket.AF_INET6:  # each family its own socket, as asyncio binds
                sock.setsockopt(socket.IPPROTO_IPV6, socket.IPV6_V6ONLY, 1)
            sock.bind(addr)
            sock.listen(100)  # asyncio's backlog
            sock.setblocking(False)
        except OSError as exc:
            for s in held:
                s.close()
            return [], f"{where} ({exc.strerror or exc})"
    return held, None


def view_port_problem(host: str, port: int) -> str | None:
    """Why `--view HOST:PORT` could not listen, or None (`reserve_view_port`, let go)."""
    held, problem = reserve_view_port(host, port)
    for sock in held:
        sock.close()
    return problem
