"""The options every command that reads motion files shares: labels from file names, formats
that carry no frame rate, AMC skeletons, CSV columns; and how motions become windows."""

from __future__ import annotations

import argparse
from pathlib import Path


def add_reading_options(parser: argparse.ArgumentParser) -> None:
    group = parser.add_argument_group("reading motion files")
    group.add_argument(
        "--pattern",
        help="labels and subject from file names in a folder of BVH / AMC / CSV / NPZ / PTD files, e.g. "
        "'{subject}_{action}_{rep}' (a labels.csv beside the files is read too: file, subject, action[, affect])",
    )
    group.add_argument(
        "--source-fps",
        dest="read_fps",
        type=float,
        metavar="HZ",
        help="frame rate of files that carry none (PTD: 60 otherwise, AMC: 120, CSV without a time column)",
    )
    group.add_argument("--asf", type=Path, help="the ASF skeleton of AMC files (default: <subject>.asf beside each)")
    group.add_argument(
        "--joint-map",
        type=Path,
        metavar="TOML",
        help='CSV: bml15_joint = "column name" lines, for joint names the built-in map does not know',
    )
    group.add_argument("--up", choices=("z", "y"), help="CSV: the up axis (default z)")
    group.add_argument("--unit", choices=("m", "cm", "mm"), help="CSV: the unit of the coordinates (default m)")  # fmt: skip


def reading_options(args: argparse.Namespace) -> dict:
    """The options given, for ``read_file`` / ``scan_motions(read_options=...)`` (``--pattern``
    is ``args.pattern``); a named file that does not exist is refused here, as no format may
    read it."""
    from motionsynth.core.errors import MotionsynthError

    for flag, path in (("--asf", args.asf), ("--joint-map", args.joint_map)):
        if path is not None and not path.is_file():
            raise MotionsynthError(f"{flag} {path} does not exist")
    pairs = {"fps": args.read_fps, "asf": args.asf, "joint_map": args.joint_map, "up": args.up, "unit": args.unit}
    return {k: (str(v) if isinstance(v, Path) else v) for k, v in pairs.items() if v is not None}


def add_window_options(parser: argparse.ArgumentParser, seed: bool = True) -> None:
    """``--window-mode``, ``--window``, ``--pad`` and (where a model is trained) ``--seed-frames``."""
    group = parser.add_argument_group("cutting motions into windows")
    group.add_argument(
        "--window-mode", action="append", default=[], metavar="MODE[:ACTION,...]",
        help="how motions become windows, per action: slide (windows every --stride frames), cycle (gait cycles), "
        "normalise (each motion, e.g. a 1-3 s clip of one repetition, time-normalised to one window); a mode "
        "without actions applies to every action not named (repeatable; default: cycle:walk, slide for the rest)",
    )  # fmt: skip
    group.add_argument("--window", type=int, default=None, metavar="FRAMES",
                       help="frames per window and per gait cycle (default 125)")  # fmt: skip
    group.add_argument(
        "--pad", choices=("none", "hold"), default="none",
        help="sliding windows: a motion shorter than a window is left out (none, default) or held still before and "
        "after to fill one window (hold)",
    )  # fmt: skip
    if seed:
        group.add_argument(
            "--seed-frames", type=int, default=None, metavar="FRAMES",
            help="frames each window's continuation is generated from (default 25, the paper's T); the models "
            "generate chunks as long, as many as fit in the window",
        )  # fmt: skip


def window_options(args: argparse.Namespace) -> dict:
    """The keywords of ``reproduce`` / ``compare`` for the window options given."""
    out = {"window_modes": tuple(args.window_mode), "pad": args.pad}
    if args.window is not None:
        out["window"] = args.window
    if getattr(args, "seed_frames", None) is not None:
        out["seed_frames"] = args.seed_frames
    return out
