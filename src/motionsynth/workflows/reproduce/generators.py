"""Stage 2: the generators and their synthetic windows.

For each protocol (LOSO, stratified k-fold) and model, one generator per generator fold,
trained without any recording of that fold's held-out windows; for LOSO scarcity, one more per
fraction and fold, trained only on the scarce subset it augments (``--scarcity-generators
full``: the first version's shortcut, the full generators, labelled as such in the report).
Each generator then continues every window of the data set from its first P frames.
"""

from __future__ import annotations

import json
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from motionsynth.core.atomic import write_arrays_atomic, write_bytes_atomic
from motionsynth.core.errors import DataError
from motionsynth.data.prepare import PreparedData, save_prepared, subset
from motionsynth.evaluation.protocols import check_leakage, kfold, loso, scarce
from motionsynth.generation import Synthesizer, generate_for_windows
from motionsynth.training.checkpoint import checkpoints, load_checkpoint
from motionsynth.training.config import Config
from motionsynth.training.run import resume, train
from motionsynth.workflows.reproduce.context import Context, file_stamp
from motionsynth.workflows.reproduce.presets import SCARCITY_MODELS


@dataclass(frozen=True, eq=False)
class Job:
    protocol: str  # "loso" or "kfold"
    key: str  # the model
    fold: int  # the generator fold
    fraction: float  # 1.0, or the scarcity fraction of the subset it trains on
    train: np.ndarray  # the windows it trains on
    held: np.ndarray  # its generator fold's held-out windows (its test split)
    config: Config

    @property
    def name(self) -> tuple[str, str, int, float]:
        return self.protocol, self.key, self.fold, self.fraction

    @property
    def folder(self) -> str:
        tag = "" if self.fraction >= 1.0 else f"@{round(self.fraction * 100)}%"
        return f"generators/{self.protocol}{tag}/{self.key}/fold-{self.fold}"


@dataclass
class Generated:
    run: Path
    clips: np.ndarray  # (N, W - P, J, 3): every window's continuation
    stamp: str  # of the checkpoint that made them


def protocols(ctx: Context, data: PreparedData) -> dict:
    """protocol -> (classifier folds, held-out windows per generator fold), checked for leakage."""
    p = ctx.preset
    out = {
        "loso": loso(data.subjects, p.generator_folds, 0, ctx.strict),
        "kfold": kfold(data.labels[ctx.label], data.recordings, p.kfold, p.generator_folds, 0, ctx.strict),
    }
    for folds, held in out.values():
        check_leakage(folds, held, data.recordings)
    return out


def scarcity_train(held: np.ndarray, labels: np.ndarray, fraction: float, fold: int) -> np.ndarray:
    """The scarce subset a LOSO scarcity generator of generator fold ``fold`` trains on."""
    outside = np.setdiff1d(np.arange(len(labels)), held)
    return scarce(outside, labels, fraction, seed=7919 * (fold + 1) + round(fraction * 100))


def jobs(ctx: Context, data: PreparedData, plans: dict, models: dict) -> list[Job]:
    labels = data.labels[ctx.label]
    everything = np.arange(len(data.windows))
    out = []
    for protocol, (_, held) in plans.items():
        for key, (_, config) in models.items():
            for j, hold in enumerate(held):
                out.append(Job(protocol, key, j, 1.0, np.setdiff1d(everything, hold), hold, config))
                if protocol != "loso" or ctx.scarcity_generators != "subset" or key not in SCARCITY_MODELS:
                    continue
                for fraction in ctx.preset.scarcity:
                    out.append(Job(protocol, key, j, fraction, scarcity_train(hold, labels, fraction, j), hold, config))
    return out


def run_jobs(ctx: Context, data: PreparedData, all_jobs: list[Job]) -> dict:
    """name -> Generated for every job; under torchrun each rank trains its share and then
    reads the others'."""
    generated = {}
    for job in ctx.mine(all_jobs):
        generated[job.name] = ctx.timed("generators", _generated, ctx, job, data)
    ctx.barrier()
    for job in all_jobs:  # the other ranks' jobs are finished now: read them
        if job.name not in generated:
            generated[job.name] = _generated(ctx, job, data)
    return generated


def _generated(ctx: Context, job: Job, data: PreparedData) -> Generated:
    run = generator(ctx, job, data)
    return synthesise(ctx.out / job.folder, run, data)


def generator(ctx: Context, job: Job, data: PreparedData) -> Path:
    """A generator trained on ``job.train``: reused when finished, resumed when not."""
    folder = ctx.out / job.folder
    done = folder / "done.json"
    if done.is_file():
        record = json.loads(done.read_text())
        run = folder / record["run"]
        if checkpoints(run) and checkpoints(run)[-1].name == record.get("checkpoint"):
            return run
    prepared = folder / "prepared"
    if not (prepared / "manifest.json").is_file():
        folder.mkdir(parents=True, exist_ok=True)
        keep = np.union1d(job.train, job.held)
        save_prepared(subset(data, keep, job.held), prepared, overwrite=True)
    runs = sorted((folder / "runs").glob("*")) if (folder / "runs").is_dir() else []
    started = [r for r in runs if checkpoints(r)]
    config = job.config
    if started:
        ctx.say(f"  resuming {ctx.relative(started[-1])}")
        run = resume(started[-1], progress=ctx.progress, alone=True)
    else:
        ctx.say(f"  training {job.folder} ({config.train.iterations} iterations, {len(job.train)} windows)")
        run = train(config, prepared, folder / "runs", progress=ctx.progress and ctx.main, alone=True)
    last = checkpoints(run)[-1]
    step = int(load_checkpoint(last)["step"])
    if step < config.train.iterations:
        raise DataError(f"{run} stopped at iteration {step} of {config.train.iterations}")
    record = {"run": str(run.relative_to(folder)), "checkpoint": last.name, "step": step, "rank": ctx.rank}
    write_bytes_atomic(done, json.dumps(record).encode())
    return run


def synthesise(folder: Path, run: Path, data: PreparedData) -> Generated:
    """Every window's continuation by the run's last checkpoint, kept in ``synthetic.npz``
    with that checkpoint's stamp: a resumed or retrained generator makes them again."""
    path = folder / "synthetic.npz"
    stamp = file_stamp(checkpoints(run)[-1])
    if path.is_file():
        with np.load(path, allow_pickle=False) as archive:
            if "made_from" in archive.files and str(archive["made_from"]) == stamp:
                return Generated(run, archive["clips"], stamp)
    clips = generate_for_windows(Synthesizer.from_run(run), data, np.arange(len(data.windows)))
    write_arrays_atomic(path, clips=clips, made_from=np.array(stamp))
    return Generated(run, clips, stamp)
