"""Where a run stops: the classification accuracy score (CAS) of every kept checkpoint of one
model of a `motionsynth compare` folder, beside a stopping measure that needs no held-out data.

For each checkpoint (weight average), with the scoreboard's own evaluator (cached) and CAS
classifier (trained on clips generated from the training subjects' seeds):
- CAS on the held-out real clips, per action (the scoreboard's figure; for analysis only);
- the same classifier's accuracy on the training subjects' real continuations, which a run
  could use to pick where to stop without looking at the held-out subjects;
- the real-trained evaluator's accuracy on generated held-out and training clips.

The quick preset keeps one checkpoint; train with `--set NAME:train.checkpoint_every=100` to
keep the last three (`train.keep_checkpoints`).

    python benchmarks/bench_checkpoints.py DIR [--model improved] [--from 300]
"""

from __future__ import annotations

import argparse
from pathlib import Path

import numpy as np

from bench_cas_gap import compare_folder  # beside this file
from motionsynth.evaluation.classify import Pool, Task, train_batched
from motionsynth.evaluation.recogniser import flat, recall_per_class
from motionsynth.generation import Synthesizer
from motionsynth.generation.synthesizer import generate_for_windows
from motionsynth.training.checkpoint import checkpoints


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("folder", type=Path, help="a finished `motionsynth compare --out` folder")
    parser.add_argument("--model", default="improved", help="the model's name in that folder")
    parser.add_argument("--from", dest="first", type=int, default=0, help="skip checkpoints before this iteration")
    args = parser.parse_args()
    p, prepared, run, synthesizer, evaluator = compare_folder(args.folder, args.model)
    prior = synthesizer.config.model.prior
    test, train = prepared.select("test"), prepared.select("train")
    y_test = evaluator.labels(prepared.labels["action"][test])
    y_train = evaluator.labels(prepared.labels["action"][train])
    real = np.concatenate([flat(prepared.windows[test, prior:]), flat(prepared.windows[train, prior:])])
    print(
        f"{run.name}: evaluator accuracy on held-out real clips {evaluator.accuracy:.3f}; classes {evaluator.classes}"
    )
    for path in checkpoints(run):
        step = int(path.stem.split("-")[1])
        if step < args.first:
            continue
        synthesizer = Synthesizer.from_run(run, step=step)
        generated = flat(generate_for_windows(synthesizer, prepared, train, seed=7))  # as the scoreboard's CAS
        on_test = evaluator.features(flat(generate_for_windows(synthesizer, prepared, test)))[1]
        pool = Pool(np.concatenate([generated, real]), np.concatenate([y_train, y_test, y_train]), evaluator.classes)
        n, m = len(generated), len(y_test)
        task = Task("generated-only", np.arange(n), np.arange(n, n + len(real)), seed=0)
        predicted = train_batched(pool, [task], p.classifier)[0]  # one classifier, both real sets
        recall = recall_per_class(predicted[:m], y_test, evaluator.classes)
        per_action = "/".join(f"{recall[c] / evaluator.recall[c]:.2f}" for c in evaluator.classes)
        print(
            f"  iteration {step:6d}: CAS {np.mean(predicted[:m] == y_test) / evaluator.accuracy:.3f} [{per_action}]; "
            f"on the training subjects' real clips {np.mean(predicted[m:] == y_train):.3f}; evaluator on generated "
            f"held-out {np.mean(on_test == y_test):.3f}, training {np.mean(evaluator.features(generated)[1] == y_train):.3f}",
            flush=True,
        )


if __name__ == "__main__":
    main()
