"""``motionsynth``: the command-line entry point.

Errors a user can fix (:class:`MotionsynthError`) print one line and exit 2; nothing prints a
traceback unless ``MOTIONSYNTH_DEBUG=1`` is set.
"""

from __future__ import annotations

import argparse
import os
import sys
import warnings
from collections.abc import Sequence

from motionsynth import __version__
from motionsynth.cli import compare as compare_commands
from motionsynth.cli import data as data_commands
from motionsynth.cli import export as export_commands
from motionsynth.cli import generate as generate_commands
from motionsynth.cli import quickstart as quickstart_commands
from motionsynth.cli import render as render_commands
from motionsynth.cli import reproduce as reproduce_commands
from motionsynth.cli import train as train_commands
from motionsynth.cli import view as view_commands
from motionsynth.core.errors import MotionsynthError

EXIT_USER_ERROR = 2
EXIT_INTERRUPTED = 130


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="motionsynth",
        description="Controllable human motion synthesis (Attention WGAN-GP) and its evaluation.",
    )
    parser.add_argument("--version", action="version", version=f"motionsynth {__version__}")
    commands = parser.add_subparsers(dest="command", metavar="COMMAND", required=True)
    data_commands.register(commands)
    train_commands.register(commands)
    quickstart_commands.register(commands)
    generate_commands.register(commands)
    export_commands.register(commands)
    reproduce_commands.register(commands)
    compare_commands.register(commands)
    render_commands.register(commands)
    view_commands.register(commands)
    return parser


def _warning_line(message, category, filename, lineno, file=None, line=None) -> None:
    print(f"warning: {message}", file=sys.stderr)


def main(argv: Sequence[str] | None = None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    warnings.showwarning = _warning_line
    try:
        return int(args.handler(args) or 0)
    except MotionsynthError as error:
        if os.environ.get("MOTIONSYNTH_DEBUG") == "1":
            raise
        print(f"motionsynth: error: {error}", file=sys.stderr)
        return EXIT_USER_ERROR
    except KeyboardInterrupt:
        print("motionsynth: interrupted", file=sys.stderr)
        return EXIT_INTERRUPTED


def entry_point() -> None:
    sys.exit(main())


if __name__ == "__main__":
    entry_point()
