"""Where in its chunk does a generator move? The joint-angle speed by chunk phase, from `motionsynth compare` folders.

Per folder, model and action, the script rolls out 32 held-out seeds (evenly spaced, as the
scoreboard picks them) for 10 s and prints the mean absolute change of every joint angle from
one frame to the next (degrees per frame) at each of the chunk's frames, averaged over the
chunks after the seed, the rollouts and the angles; then the peak phase over the median one.
The first phase is the step across the seam, from the seed's last frame. The real held-out
continuations, cut into chunks the same way, give the reference: real motion has no chunks, so
its profile is flat. A generator that replays one excursion per call shows peaks at fixed
phases and slows down at every seam; the scoreboard's chunk-locked share counts the same thing
as a share of variance, this shows where it sits:

    python benchmarks/bench_chunk_phase.py DIR [DIR ...] [--model improved] [--of position]

With ``--of position`` it prints the mean joint speed (millimetres per frame) instead, which is
what ``loss.phase`` flattens by default: a generator can flatten one and not the other (a knee
near straight turns by degrees for a step of millimetres).

Nothing in the folders changes.
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

import numpy as np

from bench_cas_gap import compare_folder
from motionsynth.evaluation.metrics import joint_angles
from motionsynth.evaluation.scoreboard import action_index, rollout_positions, rollout_seeds


def phase_profile(positions: np.ndarray, skeleton, start: int, chunk: int, of: str = "angle") -> np.ndarray:
    """(N, T, J, 3) metres -> (chunk,) mean |joint-angle change| per frame (degrees), or with
    ``of="position"`` mean joint speed (millimetres per frame), at each phase of the chunks after
    frame ``start``."""
    if of == "angle":
        steps = np.abs(np.diff(joint_angles(positions, skeleton)[:, start - 1 :], axis=1))
    else:
        steps = 1000.0 * np.linalg.norm(np.diff(positions[:, start - 1 :], axis=1), axis=-1)
    # the first step crosses the seam
    whole = steps.shape[1] // chunk * chunk
    return steps[:, :whole].reshape(len(steps), -1, chunk, steps.shape[-1]).mean(axis=(0, 1, 3))


def _line(name: str, profile: np.ndarray) -> str:
    peak = profile.max() / np.median(profile)
    return f"  {name:9s} peak / median {peak:4.2f} (phase {int(profile.argmax()):2d}): " + " ".join(
        f"{v:.2f}" for v in profile
    )


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("folders", type=Path, nargs="+", help="finished `motionsynth compare --out` folders")
    parser.add_argument("--model", action="append", help="a model's name in them (default: all)")
    parser.add_argument("--of", choices=("angle", "position"), default="angle", help="joint angles or positions")
    args = parser.parse_args()
    for folder in args.folders:
        board = json.loads((folder / "scoreboard.json").read_text())
        for model in args.model or list(board["runs"]):
            _, prepared, _, synthesizer, _ = compare_folder(folder, model)
            c = synthesizer.config.model
            what = "|joint-angle change| (degrees" if args.of == "angle" else "joint speed (millimetres"
            print(f"{folder.name} {model}: {what} per frame) at each frame of the chunk")
            for action, index in action_index(prepared, prepared.select("test")).items():
                seeds = rollout_seeds(index, 32)
                positions, _ = rollout_positions(synthesizer, prepared, seeds, 10.0)
                real = prepared.windows[seeds].reshape(len(seeds), prepared.windows.shape[1], -1, 3)
                print(f" {action}")
                print(_line("real", phase_profile(real, synthesizer.skeleton, c.prior, c.future, args.of)))
                print(_line(model, phase_profile(positions, synthesizer.skeleton, c.prior, c.future, args.of)))


if __name__ == "__main__":
    main()
