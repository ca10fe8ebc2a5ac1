"""``motionsynth compare``: the scoreboard of model quality."""

from __future__ import annotations

import argparse
from pathlib import Path

from motionsynth.cli.reading import add_reading_options, add_window_options, reading_options, window_options
from motionsynth.core.atomic import check_parent


def register(commands: argparse._SubParsersAction) -> None:
    parser = commands.add_parser(
        "compare",
        help="train several models with the same budget and measure them side by side (the scoreboard)",
        description="Train every model of a preset (default: the paper's model as published, the improved model and the "
        "LSTM baseline) on the same prepared data with the same training budget, then measure all of them on the same "
        "held-out subjects: FID over its real floor, the classification accuracy score, diversity, multimodality, and "
        "30 s rollouts (bone error, acceleration, energy, foot skating, NPSS, seams). Writes DIR/scoreboard.json, "
        "DIR/scoreboard.md and DIR/rollouts-<action>.png. Resumable: run the same command again to continue.",
    )
    parser.add_argument("--out", type=Path, required=True, help="folder for everything")
    parser.add_argument(
        "--preset", default="quick", choices=("smoke", "quick", "full"),
        help="smoke (seconds, tests), quick (under 30 minutes on 2 CPU cores, default), full (a GPU)",
    )  # fmt: skip
    parser.add_argument(
        "--data",
        type=Path,
        help="a prepared folder, a Body Movement Library folder, an NPZ or other motion file, or a folder of motion "
        "files (default: the built-in synthetic library)",
    )
    add_reading_options(parser)
    add_window_options(parser)
    parser.add_argument("--models", help="comma-separated subset of the preset's models (default: all of them)")
    parser.add_argument(
        "--set", action="append", default=[], metavar="MODEL:KEY=VALUE",
        help="change one model's config, e.g. improved:train.iterations=1000 (repeatable)",
    )  # fmt: skip
    parser.add_argument(
        "--variant", action="append", default=[], metavar="NAME=MODEL",
        help="one more model in the same run: a copy of the preset's MODEL named NAME, changed with --set NAME:KEY=VALUE "
        "(e.g. --variant improved-seed1=improved --set improved-seed1:train.seed=1; repeatable)",
    )  # fmt: skip
    parser.add_argument(
        "--seeds", type=_seeds, metavar="S,S,...",
        help="train every model once per training seed (runs MODEL-seedS) and add each model's mean and range over "
        "them to the scoreboard, e.g. --seeds 0,1,2,3,4: one run says little where runs of one setting differ",
    )  # fmt: skip
    parser.set_defaults(handler=run_compare)


def _seeds(text: str) -> list[int]:
    try:
        seeds = [int(part) for part in text.split(",") if part.strip()]
    except ValueError:
        seeds = []
    if not seeds:
        raise argparse.ArgumentTypeError(f"expected comma-separated whole numbers, got {text!r}")
    return seeds


def run_compare(args: argparse.Namespace) -> int:
    from motionsynth.workflows.compare import compare

    check_parent(args.out)
    models = [m.strip() for m in args.models.split(",") if m.strip()] if args.models else None
    compare(args.out, preset=args.preset, data=args.data, models=models, overrides=args.set, variants=args.variant,
            pattern=args.pattern, seeds=args.seeds,
            read_options=reading_options(args), **window_options(args))  # fmt: skip
    return 0
