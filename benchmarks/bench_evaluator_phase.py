"""How the recognition evaluator reads real walking cut two ways (not a test: a measurement).

    python benchmarks/bench_evaluator_phase.py [PREPARED] [--clips-per-walk 4]

PREPARED: a prepared folder of the built-in synthetic library (default: a quickstart's,
``quickstart/prepared``). The evaluator (trained once on the real training windows, cached, as
the quickstart's) is shown the held-out subjects' real walks (1) as ``data prepare`` cuts them:
gait cycles time-normalised to the window, the seed frames left out, and (2) as 100-frame clips
at the walks' median cycle rate starting at random moments. Prints the share recognised as
walking in each case: why evaluation/timeline.py judges a take's walking on its first whole
gait cycle.
"""

from __future__ import annotations

import argparse
from pathlib import Path

import numpy as np

import motionsynth
from motionsynth.data.prepare import load_prepared
from motionsynth.data.preprocess import canonicalise, resample
from motionsynth.data.synthetic.library import cache_dir
from motionsynth.evaluation.recogniser import evaluator_of, flat
from motionsynth.workflows.quickstart import EVALUATOR


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("prepared", type=Path, nargs="?", default=Path("quickstart/prepared"))
    parser.add_argument("--prior", type=int, default=25)
    parser.add_argument("--clips-per-walk", type=int, default=4)
    args = parser.parse_args()
    data = load_prepared(args.prepared)
    train, test, labels, prior = data.select("train"), data.select("test"), data.labels["action"], args.prior
    evaluator = evaluator_of(data, train, test, "action", prior, EVALUATOR, cache_dir())
    walking = evaluator.classes.index("walk")
    cycles = test[labels[test] == "walk"]
    _, predicted = evaluator.features(flat(data.windows[cycles, prior:]))
    print(
        f"held-out real gait cycles, cut as data prepare cuts them: {np.mean(predicted == walking):.3f} of {len(cycles)}"
    )
    held_out = set(data.manifest["test_subjects"])
    source = data.manifest["source"]
    walks = [m for m in motionsynth.load_many(source) if m.subject in held_out and m.labels["action"] == "walk"]
    rate = float(np.median(data.fps[labels == "walk"]))
    rng = np.random.default_rng(0)
    clips = []
    for walk in walks:
        positions = resample(canonicalise(walk), rate).positions
        for start in rng.integers(0, len(positions) - (data.windows.shape[1] - prior), size=args.clips_per_walk):
            clips.append(positions[start : start + data.windows.shape[1] - prior])
    _, predicted = evaluator.features(flat(np.stack(clips).astype(np.float32)))
    print(f"held-out real walks, clips started at random moments ({rate:.1f} fps): "
          f"{np.mean(predicted == walking):.3f} of {len(clips)}")  # fmt: skip


if __name__ == "__main__":
    main()
