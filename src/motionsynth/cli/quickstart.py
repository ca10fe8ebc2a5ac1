"""``motionsynth quickstart``: the main job on the built-in synthetic data."""

from __future__ import annotations

import argparse
from pathlib import Path


def register(commands: argparse._SubParsersAction) -> None:
    parser = commands.add_parser(
        "quickstart",
        help="synthesise data, train the improved Attention WGAN-GP on the CPU, generate and check samples",
        description="The main job on a fresh install: build the built-in SYNTHETIC library, prepare it (6 subjects held out), "
        "train the improved Attention WGAN-GP (skeleton-exact, trained on its own rollouts) with its CPU-sized preset, generate "
        "samples of every action from held-out subjects' seeds, and check them against held-out real data (a recogniser trained "
        "on real data only, 30 s rollouts). Writes DIR/prepared, DIR/runs/NNNNN-improved, DIR/samples.npz, DIR/quickstart.json.",
    )
    parser.add_argument(
        "--out", type=Path, default=Path("quickstart"), help="folder for everything (default ./quickstart)"
    )
    parser.add_argument(
        "--iterations", type=int, help="training iterations (default: the preset's); fewer for a smoke test"
    )
    parser.add_argument(
        "--config",
        default="improved",
        help="preset or TOML file (default improved; quickstart = the paper's algorithm, CPU-sized)",
    )
    parser.add_argument("--no-pictures", action="store_true", help="skip the GIF, pose strip and viewer page")
    parser.set_defaults(handler=run_quickstart)


def run_quickstart(args: argparse.Namespace) -> int:
    from motionsynth.workflows.quickstart import quickstart

    report = quickstart(args.out, iterations=args.iterations, config=args.config, pictures=not args.no_pictures)
    print("data: " + report["data"])
    print(f"run: {report['run']}\nsamples: {report['samples']}")
    for name, value in report["summary"].items():
        print(f"  {name}: {value:.4g}")
    for name, ok in report["checks"].items():
        print(f"  {'PASS' if ok else 'FAIL'} {name}")
    t = report["timeline"]
    print(f"timeline {t['timeline']} ({t['takes']} takes): seams "
          + ", ".join(f"{b['jump_over_real_step']:.2f}" for b in t["boundaries"]) + " x the real frame step; recognised "
          + ", ".join(f"{s['action']} {100 * s['recognised']:.0f} %" for s in t["segments"]) + " (goals: <= 2, >= 80 %)")  # fmt: skip
    for name, path in report["pictures"].items():
        print(f"{name}: {path}")
    print(f"report: {args.out / 'quickstart.json'}")
    return 0 if report["all_checks_pass"] else 1
