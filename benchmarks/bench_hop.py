"""Only the first frames of each generator call: a sampling-only probe of the chunk-locked motion.

The improved model moves most in the middle of each 25-frame call and nearly stops at its end
(docs/trials/seams-and-smoothing.md, "Where in its chunk the generator moves"), and it waits
more than a second after a still seed (docs/trials/arms-feet-and-30s.md, "How soon the
generator sets off"). This script samples a compare folder's model keeping only the first HOP
frames of every call, each next call continuing from them, so the stop at the end of a call is
never shown, and prints for each HOP:
- the classification accuracy score, with the scoreboard's five classifiers, seeds and cached
  real-trained side (HOP = model.future gives the scoreboard's own CAS back);
- per action, after the stillest quarter of the held-out seeds (as `bench_onset.py`), how far
  the body has moved from the seed's last pose at frames 20 and 50 (m), the share of held-out
  continuations that stay put, and the median and 90th percentile of how far the wrists reach
  over a continuation (m), real and generated.

The model is not retrained: a call's later frames are what it was trained to emit, so this
shows what the end of each call costs, not what a model trained this way would do.

    python benchmarks/bench_hop.py DIR [--model improved] [--hop 25 --hop 13]
"""

from __future__ import annotations

import argparse
from pathlib import Path

import numpy as np

from bench_cas_gap import compare_folder  # beside this file
from bench_onset import PUT, moved, stillest
from motionsynth.data.synthetic.library import cache_dir
from motionsynth.evaluation import quality
from motionsynth.evaluation.recogniser import flat
from motionsynth.evaluation.scoreboard import _mean_scores, action_index, trained_only_on
from motionsynth.generation.synthesizer import generate_for_windows
from motionsynth.workflows.compare import _cas_reference


def reach(clips: np.ndarray, seeds: np.ndarray, skeleton) -> np.ndarray:
    """(N,) the larger wrist's extent over each continuation (bench_cas_gap.py's measure)."""
    return quality.postures(clips, skeleton, quality.seed_ground(seeds, skeleton))["extent"]


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("folder", type=Path, help="a finished `motionsynth compare --out` folder")
    parser.add_argument("--model", default="improved", help="the model's name in that folder")
    parser.add_argument("--hop", type=int, action="append", help="frames kept per call (default: 25 and 13)")
    args = parser.parse_args()
    p, prepared, _, synthesizer, evaluator = compare_folder(args.folder, args.model)
    prior, future = synthesizer.config.model.prior, synthesizer.config.model.future
    bad = [hop for hop in args.hop or [] if not 1 <= hop <= future]
    if bad:
        raise SystemExit(f"--hop must be between 1 and model.future ({future}) frames, got {bad[0]}")
    test, train = prepared.select("test"), prepared.select("train")
    reference = _cas_reference(prepared, train, test, prior, evaluator, p, cache_dir())
    labels, y = (evaluator.labels(prepared.labels["action"][i]) for i in (train, test))
    real = flat(prepared.windows[test, prior:])
    for hop in args.hop or [25, 13]:
        clips = flat(generate_for_windows(synthesizer, prepared, train, seed=7, keep=hop))  # as the scoreboard's CAS
        scores = _mean_scores(
            trained_only_on(clips, labels, real, y, evaluator.classes, p.classifier, reference["seeds"]),
            y,
            evaluator.classes,
        )
        per_action = " / ".join(f"{scores['recall'][c] / reference['recall'][c]:.2f}" for c in evaluator.classes)
        print(f"keeping {hop} frames of each call: CAS {scores['accuracy'] / reference['accuracy']:.3f} ({per_action})")
        for action, index in action_index(prepared, test).items():
            windows = prepared.windows[index]
            generated = generate_for_windows(synthesizer, prepared, index, seed=7, keep=hop)
            last, still = windows[:, prior - 1], stillest(windows, prior)
            real_moved, own_moved = moved(windows[:, prior:], last), moved(generated, last)
            real_reach = reach(windows[:, prior:], windows[:, :prior], prepared.skeleton)
            own_reach = reach(generated, windows[:, :prior], prepared.skeleton)
            print(
                f"  {action}: moved at frames 20 / 50 after still seeds, real {real_moved[still, 19].mean():.2f} / "
                f"{real_moved[still, 49].mean():.2f}, generated {own_moved[still, 19].mean():.2f} / "
                f"{own_moved[still, 49].mean():.2f}; stays put, real {np.mean(real_moved.max(1) < PUT):.2f}, generated "
                f"{np.mean(own_moved.max(1) < PUT):.2f}; wrist reach median / 90 %, real "
                f"{np.median(real_reach):.2f} / {np.quantile(real_reach, 0.9):.2f}, generated "
                f"{np.median(own_reach):.2f} / {np.quantile(own_reach, 0.9):.2f}",
                flush=True,
            )


if __name__ == "__main__":
    main()
