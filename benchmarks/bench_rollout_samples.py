"""How much do a scoreboard's 30 s measures move with the number of rollouts? From `motionsynth compare` folders.

Per folder and model, the script rolls out the held-out seeds of each action again (the
scoreboard's length, the same noise) at each ``--samples`` count (seeds evenly spaced over the
held-out windows of the action, as the scoreboard picks them), and prints NPSS at 0-5 s and
25-30 s against the real held-out continuations, their ratio (the goal: <= 1.5) with its 90 %
bootstrap interval over the rollouts (evaluation/quality.py ``npss_ratio_interval``), and the
goals the model misses with those rollouts and the folder's short-horizon scores:

    python benchmarks/bench_rollout_samples.py DIR [DIR ...] [--model improved] [--samples 16 --samples 64]

Folders measured before the quick preset took 64 rollouts per action (16 until 2026-12-23) can
so be scored as they would be now, without training again. Nothing in the folders changes.
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

from bench_cas_gap import compare_folder
from motionsynth.evaluation.scoreboard import action_index, rollout_measures
from motionsynth.workflows.scoreboard_report import goals_missed


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("folders", type=Path, nargs="+", help="finished `motionsynth compare --out` folders")
    parser.add_argument("--model", action="append", help="a model's name in them (default: all)")
    parser.add_argument("--samples", type=int, action="append", help="rollouts per action (default: 16 and 64)")
    args = parser.parse_args()
    for folder in args.folders:
        board = json.loads((folder / "scoreboard.json").read_text())
        for model in args.model or list(board["runs"]):
            p, prepared, _, synthesizer, _ = compare_folder(folder, model)
            print(f"{folder.name} {model}: NPSS 0-5 s, 25-30 s, late / early (90 % interval), {p.rollout_seconds:g} s")
            for samples in args.samples or [16, 64]:
                rollouts = {}
                for action, index in action_index(prepared, prepared.select("test")).items():
                    r = rollout_measures(
                        synthesizer, prepared, index, p.rollout_seconds, samples, board["real"][action]
                    )
                    low, high = r["npss_late_over_early_90"]
                    print(
                        f"  {action:6s} {r['samples']:3d} rollouts: {r['npss_0_5s']:.3f} {r['npss_25_30s']:.3f} "
                        f"{r['npss_late_over_early']:.2f} ({low:.2f}-{high:.2f})"
                    )
                    rollouts[action] = r
                missed = goals_missed({**board["models"][model], "rollouts": rollouts})
                print(f"  {samples} rollouts: {len(missed)} goals missed: {', '.join(missed) or 'none'}", flush=True)


if __name__ == "__main__":
    main()
