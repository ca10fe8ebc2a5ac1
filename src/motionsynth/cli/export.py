"""``motionsynth export``: motions to BVH, CSV or NPZ files for other tools."""

from __future__ import annotations

import argparse
import re
from pathlib import Path

from motionsynth.core.errors import MotionsynthError

FORMATS = ("bvh", "csv", "npz")


def register(commands: argparse._SubParsersAction) -> None:
    parser = commands.add_parser(
        "export",
        help="write motions as BVH (Blender, game engines), CSV or NPZ",
        description="Write every motion of FILE (any readable motion file) into --out: BVH with joint rotations from "
        "inverse kinematics on the skeleton's own tree (centimetres, Y up; helper joints <joint>.<child> where a joint "
        "has several children; each joint also carries its frame's bone length as position channels, so the file gives "
        "the positions back exactly, unless --rigid-bones), CSV with one column per joint coordinate (metres, Z up), or NPZ. "
        "A timeline's take also gets <name>.segments.csv beside it (each segment's labels, frames and seconds), and its "
        "CSV a segment column.",
    )
    parser.add_argument("file", type=Path, help="motions to export (.npz from generate, .ptd, .bvh)")
    parser.add_argument("--format", choices=FORMATS, required=True, help="bvh, csv or npz")
    parser.add_argument("--out", type=Path, required=True, help="folder to write into (created if missing)")
    parser.add_argument(
        "--rigid-bones",
        action="store_true",
        help="BVH: rotations only, with each bone's mean length (for engines that need a fixed skeleton; joints then "
        "move by the motion's bone-length deviations, printed)",
    )
    parser.set_defaults(handler=run_export)


def run_export(args: argparse.Namespace) -> int:
    from motionsynth.api import load_many, save
    from motionsynth.core.atomic import write_bytes_atomic
    from motionsynth.export.bvh import write_bvh
    from motionsynth.export.csv import write_csv
    from motionsynth.formats.csvtable import format_segments

    motions = load_many(args.file)
    if args.out.exists() and not args.out.is_dir():
        raise MotionsynthError(f"--out {args.out} exists and is not a folder")
    args.out.mkdir(parents=True, exist_ok=True)
    writers = {
        "bvh": lambda m, p: write_bvh(m, p, rigid=args.rigid_bones),
        "csv": write_csv,
        "npz": lambda m, p: save(m, p),
    }
    stem = args.file.stem
    paths = []
    for i, motion in enumerate(motions):
        name = f"{stem}-{i:03d}" if len(motions) > 1 else stem
        if motion.labels:
            name += "-" + re.sub(r"[^\w@.-]+", "_", "-".join(str(v) for _, v in sorted(motion.labels.items())))
        path = args.out / f"{name}.{args.format}"
        writers[args.format](motion, path)
        paths.append(path)
        if motion.segments:
            write_bytes_atomic(args.out / f"{name}.segments.csv", format_segments(motion).encode())
    takes = sum(bool(m.segments) for m in motions)
    print(f"wrote {len(paths)} {args.format.upper()} file(s) to {args.out}"
          + (f", and the segments of {takes} timeline take(s) as .segments.csv" if takes else ""))  # fmt: skip
    if args.format == "bvh" and args.rigid_bones:
        from motionsynth.evaluation.metrics import rigid_bone_deviation

        worst = max(rigid_bone_deviation(m) for m in motions)
        print(
            f"rigid bones: a bone differs from its mean length by up to {worst * 1000:.1f} mm; joints move by the sum along their chain"
        )
    return 0
