"""Do 30 s rollouts keep doing what their action does? From a `motionsynth compare` folder.

Per model and action, the scoreboard's rollouts (its seeds, length and sample count) are cut into
windows as long as a real continuation. The script prints the share of those windows whose
lower wrist comes within 0.6 m of the ground (a bend: a lift, a pick-up before a throw) and the
share whose trunk leans more than 30 degrees from vertical, in the first, middle and last third
of the rollout, beside the same shares over the real held-out windows of that action:

    python benchmarks/bench_long_postures.py DIR [--model improved --model lstm]

A frozen or drifting rollout shows as shares that fall, or climb, from third to third. An action
whose real windows bend and whose rollouts never do lacks that way of doing it.

Then the scoreboard's foot-skating ratio (GMD's, `quality.skating_ratio`) within the windows that
bend and within those that do not, real against the whole rollout: a real lift's feet move
in the body frame about ten times as often while it bends, so a rollout that bends more often
than real slides more even where each bend slides as a real one does.
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

import numpy as np

from bench_cas_gap import compare_folder
from motionsynth.evaluation import quality
from motionsynth.evaluation.scoreboard import action_index, rollout_positions, rollout_seeds


def thirds(prepared, positions: np.ndarray, prior: int, length: int) -> list[tuple[float, float]]:
    """``quality.posture_shares`` over the windows of ``length`` frames after the seed of each rollout, pooled
    per third of the rollout."""
    ground = quality.seed_ground(positions[:, :prior], prepared.skeleton)
    count = (positions.shape[1] - prior) // length
    out = []
    for part in np.array_split(np.arange(count), 3):
        start, stop = prior + part[0] * length, prior + (part[-1] + 1) * length
        clips = quality.segments(positions, start, stop, length)
        out.append(quality.posture_shares(clips, prepared.skeleton, np.tile(ground, len(part))))
    return out


def skating_by_posture(prepared, clips: np.ndarray, ground: np.ndarray, fps: float) -> tuple[float, float]:
    """``quality.skating_ratio`` over the (N, T, J, 3) clips that bend and over those that do not
    (NaN where there are none), each clip against its ``ground`` (N,)."""
    bend = quality.postures(clips, prepared.skeleton, ground)["bend"]
    return tuple(
        quality.skating_ratio(clips[m], fps, prepared.skeleton, ground[m]) if m.any() else float("nan")
        for m in (bend, ~bend)
    )


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("folder", type=Path, help="a finished `motionsynth compare --out` folder")
    parser.add_argument("--model", action="append", help="a model's name in that folder (default: all)")
    args = parser.parse_args()
    board = json.loads((args.folder / "scoreboard.json").read_text())
    for model in args.model or list(board["runs"]):
        p, prepared, _, synthesizer, _ = compare_folder(args.folder, model)
        prior = synthesizer.config.model.prior
        length = prepared.windows.shape[1] - prior
        joints = prepared.skeleton.joint_names
        print(
            f"{model}: bend | lean > {quality.LEAN_DEG:g} deg, real held-out windows -> rollout thirds "
            f"({p.rollout_samples} x {p.rollout_seconds:g} s per action)"
        )
        for action, index in action_index(prepared, prepared.select("test")).items():
            real = prepared.windows[index].reshape(len(index), -1, len(joints), 3)
            real_ground = quality.seed_ground(real[:, :prior], prepared.skeleton)
            real_bend, real_lean = quality.posture_shares(real[:, prior:], prepared.skeleton, real_ground)
            positions, fps = rollout_positions(
                synthesizer, prepared, rollout_seeds(index, p.rollout_samples), p.rollout_seconds
            )
            parts = thirds(prepared, positions, prior, length)
            print(
                f"  {action}: bend {real_bend:.2f} -> "
                + " / ".join(f"{b:.2f}" for b, _ in parts)
                + f" | lean {real_lean:.2f} -> "
                + " / ".join(f"{le:.2f}" for _, le in parts),
                flush=True,
            )
            count = (positions.shape[1] - prior) // length
            clips = quality.segments(positions, prior, prior + count * length, length)
            ground = np.tile(quality.seed_ground(positions[:, :prior], prepared.skeleton), count)
            real_fps = float(np.median(prepared.fps[index]))
            (rb, ru), (gb, gu) = (
                skating_by_posture(prepared, real[:, prior:], real_ground, real_fps),
                skating_by_posture(prepared, clips, ground, fps),
            )
            print(f"    skating while bent | upright: real {rb:.4f} | {ru:.4f} -> rollouts {gb:.4f} | {gu:.4f}")


if __name__ == "__main__":
    main()
