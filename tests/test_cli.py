"""The command line as a newcomer meets it: every option says what it is for."""

import argparse

from flyer.cli import _parser


def _walk(parser: argparse.ArgumentParser, path: str):
    """(path, action) of every argument of `parser` and of each of its sub-commands."""
    for action in parser._actions:
        if isinstance(action, argparse._SubParsersAction):
            for name, child in action.choices.items():
                yield from _walk(child, f"{path} {name}")
        else:
            yield path, action


def test_every_argument_of_every_sub_command_has_help_text():
    """`flyer X --help` lists each option with a description (issue 24: check-config's
    file, sim-vehicle's --duration, score's --course, plot's options and course generate's
    --count, --spacing, --min-alt, --max-alt had none)."""
    walked = list(_walk(_parser(), "flyer"))
    commands = {path for path, _ in walked}
    assert {"flyer run", "flyer check-config", "flyer sim-vehicle", "flyer score",
            "flyer plot", "flyer course generate", "flyer course report",
            "flyer replay", "flyer echo", "flyer latency-test", "flyer calibrate paddles",
            "flyer preflight"} <= commands  # fmt: skip
    bare = [f"{path} {'/'.join(a.option_strings) or a.dest}" for path, a in walked
            if not (a.help and a.help.strip()) or a.help == argparse.SUPPRESS]
    assert bare == []
