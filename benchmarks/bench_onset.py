"""How soon does a generator set off from a still seed? From `motionsynth compare` folders.

Per folder, model and action, the script takes the held-out windows whose seeds end stillest
(the quarter with the lowest mean joint speed over the seed's last 10 frames) and continues each
from its seed with the model, as the scoreboard's short horizon does (a window's length). It
prints, at several frames after the seed, how far the body has moved from the seed's last pose
(the joint that has moved furthest, metres, averaged over the windows), real continuations
first; over all the held-out windows of the action, the share of continuations in which no joint
ever moves 0.25 m from the seed's last pose ("stays put"); and over all of them too, how far
each generator call (model.future frames; the real windows cut the same way) travels from its
own start pose at several of its frames, the first call and the later ones apart (real motion
goes on moving away over a call; a generator that darts from each call's start and hovers there
does not), and the spread of the later calls' largest displacement. A generator that waits too
long after a still seed turns stretches of standing about into whole clips of it, and a
classifier trained on its clips learns standing about as whichever action stands about most
(docs/trials/arms-feet-and-30s.md, "How soon the generator sets off"). With ``--cas`` it also
trains the scoreboard's CAS classifiers (its seeds, its classifier, its cached real-trained
side) on the clips generated from the training seeds twice, with and without the continuations
that stay put, and prints both scores and the recall of the real held-out clips that stay put
and that move (takes a few minutes per model):

    python benchmarks/bench_onset.py DIR [DIR ...] [--model improved] [--cas]

Nothing in the folders changes.
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

import numpy as np

from bench_cas_gap import compare_folder
from motionsynth.data.synthetic.library import cache_dir
from motionsynth.evaluation.recogniser import flat
from motionsynth.evaluation.scoreboard import _mean_scores, action_index, trained_only_on
from motionsynth.generation.synthesizer import generate_for_windows
from motionsynth.workflows.compare import _cas_reference

FRAMES = (5, 10, 20, 35, 50, 75, 100)  # after the seed, 1-based
TRAVEL_FRAMES = (1, 5, 10, 15, 20, 25)  # of a call, 1-based
PUT = 0.25  # metres: a continuation whose joints all stay this close to the seed's last pose stays put


def moved(clips: np.ndarray, last: np.ndarray) -> np.ndarray:
    """(N, T, J, 3) continuations and (N, J, 3) seed end poses -> (N, T) the largest joint
    displacement from the seed's end pose at each frame, metres."""
    return np.linalg.norm(clips - last[:, None], axis=-1).max(axis=-1)


def stillest(windows: np.ndarray, prior: int, share: float = 0.25) -> np.ndarray:
    """Positions in ``windows`` (N, W, J, 3) of the ``share`` whose seeds end stillest (mean
    joint speed over the seed's last 10 frames)."""
    end = windows[:, prior - 10 : prior]
    speed = np.linalg.norm(np.diff(end, axis=1), axis=-1).mean(axis=(1, 2))
    return np.flatnonzero(speed <= np.quantile(speed, share))


def travel(sequences: np.ndarray, prior: int, future: int) -> list[np.ndarray]:
    """(N, P + K F, J, 3) seed and continuation -> per call, (N, F): the largest joint
    displacement from the call's start pose (the frame before it) at each of its frames, m."""
    starts = range(prior, sequences.shape[1] - future + 1, future)
    return [moved(sequences[:, s : s + future], sequences[:, s - 1]) for s in starts]


def _travel_row(name: str, sequences: np.ndarray, prior: int, future: int) -> str:
    """The mean travel at TRAVEL_FRAMES of the first call and of the later ones, and the 10th,
    50th and 90th percentiles of the later calls' largest displacement with the share past 0.3 m."""
    first, *later = travel(sequences, prior, future)
    at = [f - 1 for f in TRAVEL_FRAMES]
    mean_later = np.mean([d.mean(axis=0) for d in later], axis=0)
    largest = np.concatenate([d.max(axis=1) for d in later])
    spread = " ".join(f"{v:.2f}" for v in np.percentile(largest, [10, 50, 90]))
    return (
        f"  {name:9s} " + " ".join(f"{v:5.2f}" for v in first.mean(axis=0)[at]) + " | "
        + " ".join(f"{v:5.2f}" for v in mean_later[at]) + f" | {spread}, {np.mean(largest > 0.3):.2f}"
    )  # fmt: skip


def _row(name: str, displacement: np.ndarray) -> str:
    at = [f"{displacement[:, f - 1].mean():5.2f}" for f in FRAMES if f <= displacement.shape[1]]
    return f"  {name:9s} " + " ".join(at)


def cas_without_put(preset, prepared, synthesizer, evaluator) -> None:
    """The CAS of the scoreboard's classifiers trained on the generated training clips, with
    and without those that stay put, and their recall of the real held-out clips that stay put
    and that move, per arm action."""
    prior = synthesizer.config.model.prior
    test, train = prepared.select("test"), prepared.select("train")
    reference = _cas_reference(prepared, train, test, prior, evaluator, preset, cache_dir())
    generated = generate_for_windows(synthesizer, prepared, train, seed=7)  # as the scoreboard's CAS
    labels = evaluator.labels(prepared.labels["action"][train])
    y = evaluator.labels(prepared.labels["action"][test])
    put = moved(generated, prepared.windows[train, prior - 1]).max(axis=1) < PUT
    real_put = moved(prepared.windows[test, prior:], prepared.windows[test, prior - 1]).max(axis=1) < PUT
    real = flat(prepared.windows[test, prior:])
    for name, keep in (("all generated clips", np.ones(len(put), bool)), ("without those that stay put", ~put)):
        predicted = trained_only_on(
            flat(generated[keep]), labels[keep], real, y, evaluator.classes, preset.classifier, reference["seeds"]
        )
        accuracy = _mean_scores(predicted, y, evaluator.classes)["accuracy"]
        print(f"  CAS, {name}: {accuracy / reference['accuracy']:.3f}")
        for c, action in enumerate(evaluator.classes):
            if action == "walk":
                continue
            recall = [np.mean([np.mean(p[(y == c) & m] == c) for p in predicted]) for m in (real_put, ~real_put)]
            print(f"    real {action}: recall of those that stay put {recall[0]:.2f}, that move {recall[1]:.2f}")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("folders", type=Path, nargs="+", help="finished `motionsynth compare --out` folders")
    parser.add_argument("--model", action="append", help="a model's name in them (default: all)")
    parser.add_argument("--cas", action="store_true", help="also CAS with and without the clips that stay put")
    args = parser.parse_args()
    for folder in args.folders:
        board = json.loads((folder / "scoreboard.json").read_text())
        for model in args.model or list(board["runs"]):
            preset, prepared, _, synthesizer, evaluator = compare_folder(folder, model)
            prior = synthesizer.config.model.prior
            print(f"{folder.name} {model}: largest joint displacement from the seed's end pose (m), after still seeds")
            print(f"  {'frame':9s} " + " ".join(f"{f:5d}" for f in FRAMES))
            for action, index in action_index(prepared, prepared.select("test")).items():
                windows = prepared.windows[index]
                generated = generate_for_windows(synthesizer, prepared, index, seed=7)
                last = windows[:, prior - 1]
                real_moved, own_moved = moved(windows[:, prior:], last), moved(generated, last)
                still = stillest(windows, prior)
                print(
                    f" {action} ({len(still)} of {len(index)} seeds); stays put: real "
                    f"{np.mean(real_moved.max(axis=1) < PUT):.2f}, {model} {np.mean(own_moved.max(axis=1) < PUT):.2f}"
                )
                print(_row("real", real_moved[still]))
                print(_row(model, own_moved[still]))
                print(
                    f"  travel from each call's start pose, all seeds; frames {TRAVEL_FRAMES}: first call | later "
                    "calls | their largest: 10th / 50th / 90th percentile, share past 0.3 m"
                )
                print(_travel_row("real", windows, prior, synthesizer.config.model.future))
                print(
                    _travel_row(
                        model,
                        np.concatenate([windows[:, :prior], generated], 1),
                        prior,
                        synthesizer.config.model.future,
                    )
                )
            if args.cas:
                cas_without_put(preset, prepared, synthesizer, evaluator)


if __name__ == "__main__":
    main()
