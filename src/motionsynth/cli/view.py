"""``motionsynth view``: a self-contained HTML page that plays motions in 3-D."""

from __future__ import annotations

import argparse
from pathlib import Path


def register(commands: argparse._SubParsersAction) -> None:
    parser = commands.add_parser(
        "view",
        help="write an interactive, self-contained HTML viewer of motions",
        description="Write one HTML file (no network needed to open it) that plays the motions in 3-D: play / pause, "
        "time slider, speed, drag to orbit, and a list to pick motions (tick several to compare side by side).",
    )
    parser.add_argument("files", nargs="+", type=Path, help="motion files (.npz, .ptd, .bvh)")
    parser.add_argument("--out", type=Path, required=True, help="the page to write (.html)")
    parser.add_argument(
        "--max-motions", type=int, default=64, help="at most this many motions in the page (default 64)"
    )
    parser.set_defaults(handler=run_view)


def run_view(args: argparse.Namespace) -> int:
    from motionsynth.api import load_many
    from motionsynth.viz.viewer import write_viewer

    motions = [m for f in args.files for m in load_many(f)][: max(1, args.max_motions)]
    write_viewer(motions, args.out)
    print(f"wrote {args.out} ({len(motions)} motion(s)); open it in a browser")
    return 0
