"""How much of the synthetic library's real acceleration is its 2 mm marker noise.

Builds the same recordings twice in one process, with the library's marker noise and without
it (every other random draw is the same: the noise is drawn either way, at zero scale the
second time), prepares both as `motionsynth compare` does, and prints each action's mean joint
acceleration (the scoreboard's denominator, `evaluation/quality.py`) both ways.

    python benchmarks/bench_marker_noise.py [--subjects 8]
"""

from __future__ import annotations

import argparse

import numpy as np

from motionsynth.data.prepare import PrepareOptions, prepare
from motionsynth.data.synthetic import library
from motionsynth.evaluation import quality
from motionsynth.evaluation.scoreboard import action_index


def acceleration_by_action(subjects: int, noise_m: float) -> dict[str, float]:
    library.NOISE_M = noise_m  # read by make_recording at call time; workers=1 keeps it in this process
    spec = library.parse_spec(f"subjects={subjects},seed=0")
    motions = list(library.generate(spec, progress=False, workers=1))
    data = prepare(motions, PrepareOptions(test_subjects=()), progress=False)
    index = action_index(data, np.arange(len(data.windows)))
    return {
        a: quality.per_clip(quality.acceleration, data.windows[i].astype(np.float64), data.fps[i])
        for a, i in index.items()
    }


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--subjects", type=int, default=8, help="subjects of the built-in library")
    args = parser.parse_args()
    default = library.NOISE_M
    try:
        noisy, clean = acceleration_by_action(args.subjects, default), acceleration_by_action(args.subjects, 0.0)
    finally:
        library.NOISE_M = default
    for action in noisy:
        print(
            f"{action}: {noisy[action]:.2f} m/s² with {default * 1000:g} mm marker noise, {clean[action]:.2f} without "
            f"({1 - clean[action] / noisy[action]:.0%} of it is noise)"
        )


if __name__ == "__main__":
    main()
