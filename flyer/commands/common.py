"""What the sub-commands share: exit statuses, loading a config with its problems
reported, signal handling, and a link that cannot open as one line instead of a traceback."""

from __future__ import annotations

import asyncio
import signal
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
) -> Any:
    """asyncio.run(main()); a link that cannot open becomes one line (returns None)."""
    failed: list[BaseException] = []
    result: Any = None
    try:
        result = asyncio.run(main())
    except* error as group:
        failed.extend(_leaves(group))  # a TaskGroup inside a TaskGroup nests its groups
    for exc in failed:
        print(f"{prog}: {exc}", file=sys.stderr)
    if failed:
        return None
    return True if result is None else result
