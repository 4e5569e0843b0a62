"""Command line: builds the parser from flyer/commands/ and dispatches to the sub-command.

Each sub-command lives in its own module under flyer/commands/ (see its __init__).
A user's mistake (bad config, unreachable port) gets a clear line and exit status 2,
never a traceback.
"""

from __future__ import annotations

import argparse
import importlib
import os
import sys

from flyer import __version__

# re-exported: the sub-commands that import their helpers from here still find them
from flyer.commands.common import (
    EXIT_ERROR,
    EXIT_OK,
    EXIT_USAGE,
    install_signals,
    load_or_report,
    run_reporting_link_errors,
)

__all__ = ["EXIT_ERROR", "EXIT_OK", "EXIT_USAGE", "install_signals", "load_or_report",
           "main", "run_reporting_link_errors"]


def _parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(
        prog="flyer",
        description="Ground station for embodied drone flight: fly a quadcopter like a bird.",
    )
    p.add_argument("--version", action="version", version=f"flyer {__version__}")
    sub = p.add_subparsers(dest="command", required=True, metavar="COMMAND")

    from flyer.commands import CORE, MODULES

    for name in CORE + MODULES:
        importlib.import_module(f"flyer.commands.{name}").register(sub)
    return p


# a reader that closed the pipe early (`flyer replay DIR | head`): the status a shell
# gives a process that SIGPIPE ended (128 + 13), and no traceback
EXIT_PIPE = 141


def main(argv: list[str] | None = None) -> int:
    args = _parser().parse_args(argv)
    try:
        status = int(args.handler(args))
        sys.stdout.flush()  # inside the try: a pipe closed early fails here, not at exit
        return status
    except KeyboardInterrupt:
        return EXIT_OK
    except BrokenPipeError:
        # Python docs, "Note on SIGPIPE": point stdout at devnull so that the interpreter's
        # own flush at exit does not raise again
        devnull = os.open(os.devnull, os.O_WRONLY)
        os.dup2(devnull, sys.stdout.fileno())
        return EXIT_PIPE
