"""``motionsynth``: the command-line entry point.

Errors a user can fix (:class:`MotionsynthError`, a full disk or a folder that cannot be written)
print one line and exit 2; an unexpected error prints one line naming it, with a hint, and exits
1. Nothing prints a traceback unless ``--debug`` is given (anywhere on the command line) or
``MOTIONSYNTH_DEBUG=1`` is set.
"""

from __future__ import annotations

import argparse
import errno
import logging
import os
import sys
import warnings
from collections.abc import Sequence
from pathlib import Path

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
from motionsynth.core.atomic import storage_error
from motionsynth.core.errors import MotionsynthError

EXIT_BUG = 1
EXIT_USER_ERROR = 2
EXIT_INTERRUPTED = 130


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="motionsynth",
        description="Controllable human motion synthesis (Attention WGAN-GP) and its evaluation.",
    )
    parser.add_argument("--version", action="version", version=f"motionsynth {__version__}")
    parser.add_argument(
        "--debug", action="store_true", help="show the full traceback of any error (anywhere on the line)"
    )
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
    argv = list(sys.argv[1:] if argv is None else argv)
    debug = "--debug" in argv or os.environ.get("MOTIONSYNTH_DEBUG") == "1"
    args = build_parser().parse_args([a for a in argv if a != "--debug"])
    warnings.showwarning = _warning_line
    try:
        return int(args.handler(args) or 0)
    except KeyboardInterrupt:
        print("motionsynth: interrupted", file=sys.stderr)
        return EXIT_INTERRUPTED
    except Exception as error:
        if debug:
            raise
        return _report(error)


def _report(error: Exception) -> int:
    """One line on stderr for ``error``, and the exit status it deserves."""
    if isinstance(error, OSError):
        converted = storage_error(Path(error.filename or "a file"), error)
        if converted is not None:
            error = converted
        elif error.errno in (errno.EACCES, errno.EPERM):
            error = MotionsynthError(f"cannot write or read {error.filename or 'a file'}: {error.strerror}")
    if isinstance(error, MotionsynthError):
        print(f"motionsynth: error: {error}", file=sys.stderr)
        return EXIT_USER_ERROR
    print(
        f"motionsynth: unexpected error: {type(error).__name__}: {error} (rerun with --debug for the traceback, "
        "and please report it)",
        file=sys.stderr,
    )
    return EXIT_BUG


def entry_point() -> None:
    status = main()
    dist = sys.modules.get("torch.distributed")
    if dist is not None and dist.is_available() and dist.is_initialized():
        # a torchrun process: leave the group now, then skip the interpreter's finalisation, where
        # gloo's threads can abort a process that has finished its work ("terminate called without
        # an active exception", about one two-process run in ten even with the group left at exit)
        from motionsynth.training.distributed import teardown

        teardown()
        logging.shutdown()
        sys.stdout.flush()
        sys.stderr.flush()
        os._exit(status)
    sys.exit(status)


if __name__ == "__main__":
    entry_point()
