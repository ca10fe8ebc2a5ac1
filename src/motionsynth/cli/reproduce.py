"""``motionsynth reproduce`` and ``motionsynth evaluate``: the paper's evaluation."""

from __future__ import annotations

import argparse
import json
from pathlib import Path

from motionsynth.cli.reading import add_reading_options, add_window_options, reading_options, window_options
from motionsynth.core.atomic import check_parent, write_bytes_atomic


def register(commands: argparse._SubParsersAction) -> None:
    parser = commands.add_parser(
        "reproduce",
        help="train, evaluate and write the paper's report (Table I, scarcity, Figs. 6-7, standard metrics)",
        description="Reproduce the paper's evaluation on the built-in SYNTHETIC library, or on a library folder with --data: "
        "generators per subject-disjoint fold, the CNN classifier protocols (LOSO, stratified k-fold, 10 %% / 20 %% "
        "scarcity) with Wilcoxon tests, angle curves, motion and standard metrics, 10 s / 30 s rollouts. Writes "
        "DIR/report.md, DIR/report.html, DIR/results.json. Resumable: run the same command again to continue.",
    )
    parser.add_argument("--out", type=Path, required=True, help="folder for everything")
    parser.add_argument(
        "--preset", default="fast", choices=("smoke", "fast", "paper"),
        help="smoke (minutes), fast (40 generators: hours on 2 cores), paper (a GPU)",
    )  # fmt: skip
    parser.add_argument(
        "--data",
        type=Path,
        help="a Body Movement Library folder, an NPZ or other motion file, or a folder of motion files, with action "
        "(and optionally affect) labels and subjects (default: the built-in synthetic library)",
    )
    add_window_options(parser)
    add_reading_options(parser)
    parser.add_argument(
        "--label",
        default="action",
        choices=("action", "affect"),
        help="what the classifiers recognise: action (the paper) or affect",
    )
    parser.add_argument("--strict", action="store_true", help="one generator per test fold instead of K = 5 groups")
    parser.add_argument(
        "--scarcity-generators", default="subset", choices=("subset", "full"),
        help="subset (default): the generators that augment 10 %% / 20 %% of the data train on that subset only; "
        "full: the first version's shortcut, generators trained on all of the fold's data (labelled in the report)",
    )  # fmt: skip
    parser.set_defaults(handler=run_reproduce)

    parser = commands.add_parser(
        "evaluate",
        help="motion and standard metrics (FID, accuracy, diversity, multimodality) of one run",
        description="Generate from the seeds of a prepared data set's test split (default: the run's own) and measure the "
        "continuations against ground truth (angles, position error, bone lengths, foot skating, jitter, energy) and with "
        "a recognition network trained on the real training split (FID, accuracy, diversity, multimodality).",
    )
    parser.add_argument("--run", type=Path, required=True, help="a run folder")
    parser.add_argument("--data", type=Path, help="a prepared folder or a library folder (default: the run's data)")
    parser.add_argument(
        "--label", default="action", choices=("action", "affect"), help="what the recognition evaluator recognises"
    )
    parser.add_argument("--step", type=int, help="the checkpoint's iteration (default: the latest)")
    parser.add_argument("--repetitions", type=int, default=20, help="repetitions of the standard metrics (default 20)")
    parser.add_argument("--out", type=Path, required=True, help="output .json file")
    parser.set_defaults(handler=run_evaluate)


def run_reproduce(args: argparse.Namespace) -> int:
    from motionsynth.workflows.reproduce import reproduce

    check_parent(args.out)
    reproduce(args.out, preset=args.preset, data=args.data, label=args.label, strict=args.strict,
              scarcity_generators=args.scarcity_generators, pattern=args.pattern, read_options=reading_options(args),
              **window_options(args))  # fmt: skip
    return 0


def run_evaluate(args: argparse.Namespace) -> int:
    from motionsynth.core.errors import MotionsynthError
    from motionsynth.workflows.reproduce import evaluate_run

    if not (args.run / "config.json").is_file():
        raise MotionsynthError(f"{args.run} is not a run folder (no config.json)")
    if not 1 <= args.repetitions <= 1000:
        raise MotionsynthError(f"--repetitions must be between 1 and 1000, got {args.repetitions}")
    check_parent(args.out)
    result = evaluate_run(args.run, data=args.data, label=args.label, step=args.step, repetitions=args.repetitions)
    write_bytes_atomic(args.out, json.dumps(result, indent=1).encode())
    g = result["standard"]
    print(f"step {result['step']}: FID {g['fid']['mean']:.3f} ± {g['fid']['ci95']:.3f} (floor {g['fid_floor']['mean']:.3f}, "
          f"{g['fid_over_floor']:.1f}x; {g['fid_set_size']} vs {g['fid_set_size']} clips), accuracy {g['accuracy']['mean']:.3f} "
          f"(evaluator on real: {g['evaluator']['accuracy_on_held_out_real']:.3f}), diversity {g['diversity']['mean']:.3f} "
          f"(real {g['diversity_real']['mean']:.3f}), multimodality {g['multimodality']['mean']:.3f}")  # fmt: skip
    print(f"wrote {args.out}")
    return 0
