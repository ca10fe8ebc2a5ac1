"""``motionsynth data ...``: inspect, synthesise and prepare motion data."""

from __future__ import annotations

import argparse
import json
from pathlib import Path

from motionsynth.api import load
from motionsynth.cli.reading import add_reading_options, add_window_options, reading_options
from motionsynth.core.errors import MotionsynthError
from motionsynth.data.library import SYNTHETIC_PREFIX

# Handlers import what they need when they run: `motionsynth --help` and a bad path must not
# wait seconds for torch, scipy and scikit-learn to load.


def names(text: str) -> tuple[str, ...]:
    """A comma-separated list option: ``"a,b"`` -> ``("a", "b")``."""
    items = tuple(t.strip() for t in text.split(",") if t.strip())
    if not items:
        raise argparse.ArgumentTypeError("expected a comma-separated list of names")
    return items


def register(commands: argparse._SubParsersAction) -> None:
    parser = commands.add_parser(
        "data",
        help="inspect, synthesise and prepare motion data",
        description="Inspect, synthesise and prepare motion data.",
    )
    sub = parser.add_subparsers(dest="data_command", metavar="DATA_COMMAND", required=True)

    info = sub.add_parser(
        "info",
        help="summarise a folder, file or the synthetic library",
        description="Summarise motion data: subjects, label counts, frames, fps, gaps and files left out.",
    )
    info.add_argument(
        "path", help=f"a Body Movement Library folder, a motion file, or '{SYNTHETIC_PREFIX}subjects=30,seed=0'"
    )
    info.add_argument("--json", action="store_true", help="print one JSON object instead of a table")
    add_reading_options(info)
    info.set_defaults(handler=run_info)

    prep = sub.add_parser(
        "prepare",
        help="segment, window, split and normalise into a training set",
        description="Canonicalise, cut walking into gait cycles and other actions into windows, hold out test subjects, fit the normaliser on the training split, and write a prepared data set folder.",
    )
    prep.add_argument("path", help=f"a Body Movement Library folder, a motion file, or '{SYNTHETIC_PREFIX}...'")
    prep.add_argument("--out", required=True, type=Path, help="folder to create (must not exist unless --force)")
    prep.add_argument(
        "--fps", type=float, default=30.0, help="frame rate for windowed actions (default 30, as the paper)"
    )
    prep.add_argument("--stride", type=int, default=25, help="frames between window starts (default 25)")
    add_window_options(prep, seed=False)
    prep.add_argument("--test-subjects", type=names, default=(), help="comma-separated subjects to hold out")
    prep.add_argument(
        "--test-fraction", type=float, default=0.0, help="hold out this fraction of subjects at random instead"
    )
    prep.add_argument("--seed", type=int, default=0, help="seed for the random hold-out (default 0)")
    prep.add_argument("--mirror", action="store_true", help="add left/right mirrored copies of the training windows")
    prep.add_argument("--subjects", type=names, help="keep only these subjects")
    prep.add_argument("--actions", type=names, help="keep only these actions")
    prep.add_argument("--affects", type=names, help="keep only these affects")
    prep.add_argument("--force", action="store_true", help="replace --out if it exists")
    add_reading_options(prep)
    prep.set_defaults(handler=run_prepare)

    synth = sub.add_parser(
        "synth",
        help="write the built-in synthetic library as a PTD folder tree",
        description="Write the built-in synthetic library as a Body-Movement-Library-style folder tree (<subj>_pt/<subj>_<action>_<affect>_<rep>_fin.ptd) with a synthetic.json marker. The motions are SYNTHETIC.",
    )
    synth.add_argument("--out", required=True, type=Path, help="folder to create (must not exist unless --force)")
    synth.add_argument("--subjects", type=int, default=30, help="number of subjects (default 30)")
    synth.add_argument("--seed", type=int, default=0, help="library seed (default 0)")
    synth.add_argument(
        "--repetitions", type=int, default=10, help="repetitions of each arm action per affect (default 10)"
    )
    synth.add_argument("--walks", type=int, default=2, help="long walks per affect (default 2)")
    synth.add_argument("--force", action="store_true", help="replace --out if it exists")
    synth.set_defaults(handler=run_synth)

    cal = sub.add_parser(
        "calibrate",
        help="compare synthetic neutral walking with a real walking file, or measure how hard a library is to recognise",
        description="Run the same gait measurements on real walking recordings and on the synthetic library's neutral walks, and print them side by side. With --recognition, train the paper's CNN under leave-one-subject-out on a library (default: the built-in synthetic:subjects=30,seed=0) at 100 %%, 20 %% and 10 %% of the training data and print per-class F1 beside the paper's real-only row, and the affect accuracy.",
    )
    cal.add_argument(
        "real",
        nargs="*",
        help="real walking files (e.g. ../shared/data/real/bml/ale_walk_nu_1_fin.ptd); with --recognition: one library (a synthetic: spec or a folder)",
    )
    cal.add_argument(
        "--recognition",
        action="store_true",
        help="measure LOSO recognition difficulty (about 11 minutes on 2 cores for the default library; --steps 300: about 2)",
    )
    cal.add_argument(
        "--steps",
        type=int,
        default=None,
        help="with --recognition: Adam steps per classifier (default: the fast preset's 2400)",
    )
    cal.add_argument("--subjects", type=int, default=30, help="synthetic subjects to measure (default 30)")
    cal.add_argument("--seed", type=int, default=0, help="library seed (default 0)")
    cal.add_argument("--json", action="store_true", help="print the table as JSON")
    cal.set_defaults(handler=run_calibrate)


def _scan(
    path: str, pattern: str | None = None, read_options: dict | None = None, **filters
) -> tuple[list, list, list]:
    from motionsynth.data.library import scan_motions

    return scan_motions(path, pattern=pattern, read_options=read_options, **filters)


def run_info(args: argparse.Namespace) -> int:
    from motionsynth.data.library import left_out, summarise

    motions, skipped, notes = _scan(args.path, args.pattern, reading_options(args))
    summary = {"path": args.path, **summarise(motions, skipped, notes)}
    if args.json:
        print(json.dumps(summary, indent=2))
        return 0
    print(
        f"{summary['path']}: {summary['motions']} motions, {len(summary['subjects'])} subjects, "
        f"{summary['frames']} frames ({summary['duration_s']:.0f} s) at {', '.join(f'{f:g}' for f in summary['fps'])} fps, "
        f"{summary['gaps']} missing markers filled"
    )
    if "synthetic" in summary["sources"]:
        print("note: these motions are SYNTHETIC (motionsynth's built-in library), not recordings")
    for field, counts in summary["label_counts"].items():
        print(f"  {field}: " + ", ".join(f"{k} {v}" for k, v in counts.items()))
    if summary["subjects"]:
        print("  subjects: " + " ".join(summary["subjects"]))
    if summary["skipped"]:
        total = summary["motions"] + len(summary["skipped"])
        print("  " + left_out([item["reason"] for item in summary["skipped"]], total))
    for item in summary["skipped"]:
        print(f"  skipped {item['file']}: {item['reason']}")
    for item in summary["notes"]:
        print(f"  note {item['file']}: {item['note']}")
    return 0


def run_prepare(args: argparse.Namespace) -> int:
    from motionsynth.data.library import left_out
    from motionsynth.data.prepare import PrepareOptions, parse_window_modes, prepare, save_prepared

    options = PrepareOptions(
        fps=args.fps,
        window=PrepareOptions.window if args.window is None else args.window,
        stride=args.stride,
        pad=args.pad,
        **parse_window_modes(args.window_mode),
        test_subjects=args.test_subjects,
        test_fraction=args.test_fraction,
        seed=args.seed,
        mirror=args.mirror,
    )
    if args.out.exists() and not args.force:
        raise MotionsynthError(f"{args.out} already exists; choose another --out or pass --force")
    motions, skipped, _ = _scan(
        args.path,
        args.pattern,
        reading_options(args),
        subjects=args.subjects,
        actions=args.actions,
        affects=args.affects,
    )
    data = prepare(motions, options, source=args.path)
    data.manifest["skipped"] = [{"source": f, "reason": r} for f, r in skipped] + data.manifest["skipped"]
    save_prepared(data, args.out, overwrite=args.force)
    counts = data.manifest["counts"]
    print(
        f"wrote {args.out}: {counts['windows']} windows from {counts['motions']} motions "
        f"(train {counts['train']['windows']} from {counts['train']['subjects']} subjects, "
        f"test {counts['test']['windows']} from {counts['test']['subjects']} subjects)"
    )
    dropped = data.manifest["skipped"]
    if dropped:
        total = len(motions) + len(skipped)
        print(left_out([item["reason"] for item in dropped], total) + f" (reasons per file: {args.out}/manifest.json)")
    if data.manifest["data_source"] == "synthetic":
        print("note: prepared from SYNTHETIC motions (motionsynth's built-in library)")
    return 0


def run_synth(args: argparse.Namespace) -> int:
    from motionsynth.data.synthetic import SyntheticSpec, write_synthetic_tree

    spec = SyntheticSpec(subjects=args.subjects, seed=args.seed, repetitions=args.repetitions, walks=args.walks)
    if args.out.exists() and not args.force:
        raise MotionsynthError(f"{args.out} already exists; choose another --out or pass --force")
    count = write_synthetic_tree(spec, args.out, overwrite=args.force)
    print(
        f"wrote {count} SYNTHETIC recordings of {args.subjects} subjects to {args.out} (marker: {args.out}/synthetic.json)"
    )
    return 0


def run_calibrate(args: argparse.Namespace) -> int:
    if args.recognition:
        return _calibrate_recognition(args)
    if not args.real:
        raise MotionsynthError("data calibrate needs real walking files (or --recognition [SPEC])")
    from motionsynth.data.synthetic import SyntheticSpec
    from motionsynth.data.synthetic.calibration import calibration_table, format_table

    real = [load(p, skeleton="bml15") for p in args.real]
    spec = SyntheticSpec(subjects=args.subjects, seed=args.seed, actions=("walk",), affects=("neutral",))
    rows = calibration_table(real, spec)
    if args.json:
        print(json.dumps(rows, indent=2))
    else:
        print(
            f"real: {', '.join(args.real)}\nsynthetic: {args.subjects} subjects x {spec.walks} neutral walks (seed {args.seed})"
        )
        print(format_table(rows))
    missing = [r["measure"] for r in rows if not r["contained"]]
    if missing:
        print(f"real values outside the synthetic range: {', '.join(missing)}")
        return 1
    return 0


def _calibrate_recognition(args: argparse.Namespace) -> int:
    from dataclasses import replace

    from motionsynth.workflows.difficulty import format_difficulty, recognition_difficulty
    from motionsynth.workflows.reproduce import PRESETS

    if len(args.real) > 1:
        raise MotionsynthError(f"--recognition takes one library, got {len(args.real)}: {' '.join(args.real)}")
    source = args.real[0] if args.real else f"synthetic:subjects={args.subjects},seed={args.seed}"
    motions, _, _ = _scan(source)
    classifier = None
    if args.steps is not None:
        if args.steps < 1:
            raise MotionsynthError(f"--steps must be at least 1, got {args.steps}")
        classifier = replace(PRESETS["fast"].classifier, steps=args.steps)
    result = recognition_difficulty(motions, source, classifier=classifier)
    print(json.dumps(result, indent=2) if args.json else format_difficulty(result))
    return 0
