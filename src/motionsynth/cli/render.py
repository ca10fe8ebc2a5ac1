"""``motionsynth render``: animations and pose strips of motion files, headless."""

from __future__ import annotations

import argparse
from pathlib import Path


def register(commands: argparse._SubParsersAction) -> None:
    parser = commands.add_parser(
        "render",
        help="render motions to MP4 / GIF (animation) or PNG / PDF (pose strip)",
        description="Render the motions of one or more files, headless. .mp4 and .gif give a 3-D stick-figure animation "
        "with the motions side by side; .png and .pdf give a pose strip (poses at regular times, one row per motion).",
    )
    parser.add_argument("files", nargs="+", type=Path, help="motion files (.npz from generate, .ptd, .bvh)")
    parser.add_argument("--out", type=Path, required=True, help="output: .mp4, .gif, .png or .pdf")
    parser.add_argument("--max-motions", type=int, default=4, help="at most this many motions side by side (default 4)")
    parser.add_argument("--fps", type=float, default=30.0, help="animation frame rate (default 30)")
    parser.add_argument("--poses", type=int, default=10, help="poses per row of a pose strip (default 10)")
    parser.add_argument("--seconds", type=float, help="render only the first SECONDS of each motion")
    parser.set_defaults(handler=run_render)


def run_render(args: argparse.Namespace) -> int:
    from motionsynth.api import load_many
    from motionsynth.core.atomic import check_parent
    from motionsynth.core.errors import MotionsynthError
    from motionsynth.viz.render import ANIMATION_SUFFIXES, STRIP_SUFFIXES, pose_strip, render_animation

    suffix = args.out.suffix.lower()
    if suffix not in ANIMATION_SUFFIXES + STRIP_SUFFIXES:
        raise MotionsynthError(
            f"--out must end in one of {', '.join(ANIMATION_SUFFIXES + STRIP_SUFFIXES)}, got {args.out.name}"
        )
    check_parent(args.out)
    motions = [m for f in args.files for m in load_many(f)][: max(1, args.max_motions)]
    if args.seconds:
        motions = [m.with_positions(m.positions[: max(2, int(args.seconds * m.fps))]) for m in motions]
    if suffix in ANIMATION_SUFFIXES:
        render_animation(motions, args.out, fps=args.fps)
    else:
        pose_strip(motions, args.out, poses=args.poses)
    print(f"wrote {args.out} ({len(motions)} motion(s))")
    return 0
