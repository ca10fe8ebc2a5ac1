"""Generation speed: generated frames per second at batch 1 and 256 for the Attention WGAN-GP
generator and the LSTM baseline, in the same run, and the real-time factor (frames per second
/ 30 fps). Untrained networks of the paper preset sizes; speed does not depend on the weights.

    python benchmarks/bench_generate.py [--seconds 10]
"""

from __future__ import annotations

import argparse
import time

import torch

from motionsynth.models import ModelConfig, build_generator, rollout


def frames_per_second(kind: str, batch: int, steps: int) -> float:
    config = ModelConfig(kind=kind)
    generator = build_generator(config).eval()
    seed = torch.randn(batch, config.prior, config.channels)
    control = torch.eye(config.control)[torch.arange(batch) % config.control]
    noise = (lambda _: torch.randn(batch, config.noise)) if kind == "attention" else None
    with torch.no_grad():
        rollout(generator, seed, control, 1, noise)  # warm-up
        start = time.perf_counter()
        rollout(generator, seed, control, steps, noise)
        seconds = time.perf_counter() - start
    return batch * steps * config.future / seconds


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--steps", type=int, default=12, help="generator calls per measurement (25 frames each)")
    args = parser.parse_args()
    print(f"torch {torch.__version__}, {torch.get_num_threads()} threads, CPU; {args.steps} calls x 25 frames")
    print(f"{'generator':10s} {'batch':>5s} {'frames/s':>12s} {'real-time factor':>17s}")
    for kind in ("attention", "lstm"):
        for batch in (1, 256):
            rate = frames_per_second(kind, batch, args.steps)
            print(f"{kind:10s} {batch:5d} {rate:12,.0f} {rate / 30:16,.0f}x")


if __name__ == "__main__":
    main()
