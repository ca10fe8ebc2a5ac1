"""Batched vs one-by-one training of the protocols' classifiers, in the same run.

The shapes of the fast preset's LOSO stage: clips of 100 frames x 45 channels, the fast
preset's classifier (hidden 32, batch 32), one model per fold. Reports seconds per model-step
both ways, the speed-up (aim: at least 3x on 2 cores) and whether the predictions agree.

    python benchmarks/bench_classify.py [--models 30] [--steps 60]
"""

from __future__ import annotations

import argparse
import time

import numpy as np
import torch

from motionsynth.evaluation.classify import Pool, Task, train_batched, train_sequential
from motionsynth.workflows.reproduce import PRESETS


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--models", type=int, default=30, help="models (folds) to train")
    parser.add_argument("--steps", type=int, default=60, help="Adam steps per model")
    parser.add_argument("--clips", type=int, default=4800, help="clips in the pool")
    args = parser.parse_args()
    rng = np.random.default_rng(0)
    labels = rng.integers(0, 4, args.clips)
    t = np.linspace(0, 6, 100)
    clips = np.sin(t[None, :, None] * (1 + labels[:, None, None])) + rng.normal(0, 1.0, (args.clips, 100, 45))
    pool = Pool(clips.astype(np.float32), labels, ("knock", "lift", "throw", "walk"))
    groups = rng.integers(0, args.models, args.clips)
    tasks = [Task(f"{g}", np.flatnonzero(groups != g), np.flatnonzero(groups == g), g) for g in range(args.models)]
    config = PRESETS["fast"].classifier
    config = type(config)(**{**config.__dict__, "steps": args.steps})
    warm = type(config)(**{**config.__dict__, "steps": 3})
    train_batched(pool, tasks[:2], warm), train_sequential(pool, tasks[:2], warm)  # touch memory, warm caches
    print(f"torch {torch.__version__}, {torch.get_num_threads()} threads, CPU; {args.models} models x {args.steps} steps, "
          f"batch {config.batch_size}, hidden {config.hidden}")  # fmt: skip
    start = time.perf_counter()
    batched = train_batched(pool, tasks, config)
    seconds_batched = time.perf_counter() - start
    start = time.perf_counter()
    sequential = train_sequential(pool, tasks, config)
    seconds_sequential = time.perf_counter() - start
    steps = args.models * args.steps
    same = np.mean([np.mean(a == b) for a, b in zip(batched, sequential, strict=True)])
    print(f"one by one: {seconds_sequential:6.1f} s ({1000 * seconds_sequential / steps:.2f} ms per model-step)")
    print(f"batched:    {seconds_batched:6.1f} s ({1000 * seconds_batched / steps:.2f} ms per model-step)")
    print(f"speed-up {seconds_sequential / seconds_batched:.2f}x (aim 3x); identical predictions: {100 * same:.2f} %")


if __name__ == "__main__":
    main()
