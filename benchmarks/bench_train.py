"""Training speed on this machine: seconds per Algorithm 1 iteration split into its critic,
classifier and generator phases (paper preset, batch 64), the same for the LSTM trainer,
parameter counts and peak memory. Not part of the test suite.

    python benchmarks/bench_train.py [--iterations 10] [--config paper]
"""

from __future__ import annotations

import argparse
import resource
import tempfile
import time
import warnings
from pathlib import Path

import torch

from motionsynth.data.prepare import PrepareOptions, prepare, save_prepared
from motionsynth.data.synthetic import SyntheticSpec, load_synthetic
from motionsynth.training.config import Config
from motionsynth.training.distributed import setup
from motionsynth.training.run import _session


def measure(config: Config, data: Path, iterations: int) -> dict:
    session = _session(config, data, setup("cpu"))
    trainer = session.trainer
    trainer.iteration(0)  # warm-up
    trainer.phase_seconds.clear()
    start = time.perf_counter()
    for i in range(iterations):
        trainer.iteration(i + 1)
    total = (time.perf_counter() - start) / iterations
    phases = {k: v / iterations for k, v in trainer.phase_seconds.items()}
    parameters = {n: sum(p.numel() for p in m.parameters()) for n, m in trainer.networks.items()}
    return {"seconds_per_iteration": total, "phases": phases, "parameters": parameters}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--iterations", type=int, default=10)
    parser.add_argument("--config", default="paper")
    args = parser.parse_args()
    warnings.simplefilter("ignore")
    with tempfile.TemporaryDirectory() as folder:
        motions = load_synthetic(SyntheticSpec(subjects=6), progress=False)
        path = save_prepared(
            prepare(motions, PrepareOptions(test_fraction=0.2), progress=False), Path(folder) / "prepared"
        )
        print(f"torch {torch.__version__}, {torch.get_num_threads()} threads, CPU")
        for name, config in (
            (args.config, Config.from_toml(args.config)),
            ("quickstart", Config.from_toml("quickstart")),
            ("lstm", Config.from_toml("lstm")),
        ):
            result = measure(config, path, args.iterations)
            phases = ", ".join(f"{k} {v * 1000:.0f} ms" for k, v in result["phases"].items())
            params = ", ".join(f"{k} {v:,}" for k, v in result["parameters"].items())
            print(
                f"{name:10s} batch {config.train.batch_size}: {result['seconds_per_iteration'] * 1000:.0f} ms/iteration ({phases}); parameters: {params}"
            )
    peak = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024
    print(f"peak resident memory of this process: {peak:.0f} MB")


if __name__ == "__main__":
    main()
