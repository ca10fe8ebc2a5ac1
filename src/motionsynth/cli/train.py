"""``motionsynth train``: Algorithm 1 (or the LSTM baseline) into a numbered run folder."""

from __future__ import annotations

import argparse
from pathlib import Path

from motionsynth.core.errors import MotionsynthError


def register(commands: argparse._SubParsersAction) -> None:
    parser = commands.add_parser(
        "train",
        help="train the improved model, the Attention WGAN-GP as published or the LSTM baseline",
        description="Train on a prepared data set (motionsynth data prepare) into a new numbered run folder under --out, "
        "or continue a run with --resume. Works unchanged under torchrun --nproc-per-node N.",
    )
    parser.add_argument(
        "--config",
        default="improved",
        help="a TOML file or a preset: improved, paper, quickstart, lstm, smoke "
        "(default improved; paper = Algorithm 1 as published)",
    )
    parser.add_argument("--data", type=Path, help="a prepared data set folder")
    parser.add_argument(
        "--out", type=Path, default=Path("runs"), help="folder that receives the numbered run folder (default runs)"
    )
    parser.add_argument(
        "--set",
        dest="overrides",
        action="append",
        default=[],
        metavar="KEY=VALUE",
        help="override a config key, e.g. train.iterations=100 (repeatable)",
    )
    parser.add_argument("--resume", type=Path, metavar="RUN_DIR", help="continue this run from its latest checkpoint")
    parser.add_argument(
        "--dry-run",
        action="store_true",
        help="check the config (against --data when given) and print it, without training",
    )
    parser.set_defaults(handler=run_train)


def run_train(args: argparse.Namespace) -> int:
    from motionsynth.training.config import Config

    if args.resume:
        from motionsynth.training.run import resume

        iterations = None
        for item in args.overrides:
            key, _, value = item.partition("=")
            if key != "train.iterations":
                raise MotionsynthError(
                    f"--resume takes only --set train.iterations=N (the run's config is fixed); got {item!r}"
                )
            iterations = int(value)
        run = resume(args.resume, iterations=iterations)
        print(f"resumed and finished {run}")
        return 0
    config = Config.from_toml(args.config, args.overrides)
    if args.dry_run:  # every check training would make before its first iteration, without training
        if args.data is not None:
            from motionsynth.data.prepare import load_prepared
            from motionsynth.training.run import fit_to_data

            config = fit_to_data(config, load_prepared(args.data))[0]
        print(config.to_json())
        return 0
    if args.data is None:
        raise MotionsynthError("--data is required: a folder written by 'motionsynth data prepare'")
    from motionsynth.training.run import train

    run = train(config, args.data, args.out)
    print(f"trained {run}")
    return 0
