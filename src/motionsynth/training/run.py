"""Run folders: numbered, holding the resolved config, normaliser, stats and checkpoints.

```
RUNS/00003-paper/
  config.json        resolved config (written before training starts)
  normaliser.json    the prepared data's normaliser (fitted on its training split)
  control.json       label fields and vocabularies of the control vector
  data.json          where the training data came from (manifest summary)
  stats.jsonl        one JSON object per logged iteration, append-only
  checkpoints/checkpoint-<step>.pt
  samples/samples-<step>.npz
```
"""

from __future__ import annotations

import json
import os
import re
import time
import warnings
from collections import defaultdict
from dataclasses import dataclass, replace
from pathlib import Path

import numpy as np
import torch
import torch.distributed as dist
from tqdm import tqdm

from motionsynth.core.atomic import write_bytes_atomic
from motionsynth.core.errors import ConfigError, MotionsynthError
from motionsynth.core.progress import PlainProgress
from motionsynth.core.skeleton import Skeleton, angle_triplets
from motionsynth.data.dataset import ControlSpec, pose_sequences_to_motions
from motionsynth.data.normalise import Normaliser
from motionsynth.data.prepare import PreparedData, load_prepared
from motionsynth.formats.npz import write_npz
from motionsynth.models import rollout
from motionsynth.models.config import label_smoothing
from motionsynth.training.checkpoint import checkpoints, latest_checkpoint, load_checkpoint, save_checkpoint
from motionsynth.training.config import Config, label_contact_weight
from motionsynth.training.distributed import Context, local_rank, select_device, setup
from motionsynth.training.rollout import RolloutTrainer
from motionsynth.training.source import PairSource
from motionsynth.training.trainers import AdversarialTrainer, SupervisedTrainer, Trainer

SAMPLE_STEPS = 4  # generator calls per sample: 25 seed + 4 x 25 = 125 frames, as the paper


@dataclass
class Session:
    config: Config
    data: PreparedData
    spec: ControlSpec
    source: PairSource
    trainer: Trainer
    context: Context


def new_run_dir(root: Path, name: str) -> Path:
    """``root/NNNNN-name`` with the next free number."""
    root.mkdir(parents=True, exist_ok=True)
    numbers = [int(m.group(1)) for p in root.iterdir() if (m := re.match(r"^(\d{5})-", p.name))]
    run = root / f"{max(numbers, default=-1) + 1:05d}-{re.sub(r'[^A-Za-z0-9_.-]', '_', name)}"
    run.mkdir()
    return run


def fit_to_data(config: Config, data: PreparedData) -> tuple[Config, ControlSpec, int]:
    """The config with the data's shapes filled in, its control spec and the future frames a
    training pair needs; what the data cannot give is a :class:`ConfigError` (``--dry-run``
    with ``--data`` calls this too)."""
    spec = data.control_spec(config.data.control)
    config = config.with_data_shape(channels=data.windows.shape[2] * 3, control=spec.size)
    if config.model.smoothing_by:
        per_channel = control_smoothing(config.model.smoothing_by, spec)
        config = replace(config, model=replace(config.model, control_smoothing=per_channel))
    if config.loss.contact_by:
        weights = control_values(config.loss.contact_by, spec, "loss.contact_by", label_contact_weight)
        config = replace(config, loss=replace(config.loss, contact_weights=weights))
    if config.loss.phase_on:
        channels = tuple(sorted(sum(label_channels(config.loss.phase_on, spec, "loss.phase_on"), [])))
        config = replace(config, loss=replace(config.loss, phase_channels=channels))
    future = config.model.future * (config.train.rollout_chunks if config.rollout_training else 1)
    if config.model.prior + future > data.windows.shape[1]:
        raise ConfigError(
            f"model.prior + future frames ({config.model.prior} + {future}) exceed the prepared windows' "
            f"{data.windows.shape[1]} frames; prepare longer windows or lower train.rollout_chunks"
        )
    if config.model.kind == "kinematic" and data.skeleton.name != config.model.skeleton:
        raise ConfigError(
            f"model.skeleton is {config.model.skeleton!r} but the data's skeleton is {data.skeleton.name!r}"
        )
    return config, spec, future


def label_channels(labels, spec: ControlSpec, key: str) -> list[list[int]]:
    """Each label's control channels (in every field that has it). A label the data has not
    gets none, with one warning that names ``key`` and lists the data's labels: a preset cannot
    know a user's labels."""
    found = [
        [block.start + spec.vocab[f].index(label) for f, block in spec.slices().items() if label in spec.vocab[f]]
        for label in labels
    ]
    absent = [label for label, hits in zip(labels, found) if not hits]
    if absent:
        known = ", ".join(v for f in spec.fields for v in spec.vocab[f])
        warnings.warn(
            f"{key}: this data has no label {', '.join(map(repr, absent))}, so "
            f"{'that item is' if len(absent) == 1 else 'those items are'} skipped; the labels are: {known}",
            stacklevel=3,
        )
    return found


def control_values(items: tuple[str, ...], spec: ControlSpec, key: str, parse) -> tuple[float, ...]:
    """``key``'s "label=value" items (each read by ``parse``) -> a value per control channel (-1
    where no item names that channel's label; an item whose label the data has not is skipped
    with a warning, :func:`label_channels`)."""
    per_channel = [-1.0] * spec.size
    parsed = [parse(item) for item in items]
    for (_, value), hits in zip(parsed, label_channels([label for label, _ in parsed], spec, key)):
        for channel in hits:
            per_channel[channel] = value
    return tuple(per_channel)


def control_smoothing(items: tuple[str, ...], spec: ControlSpec) -> tuple[float, ...]:
    """``model.smoothing_by``'s items -> a sigma per control channel (:func:`control_values`)."""
    return control_values(items, spec, "model.smoothing_by", label_smoothing)


def _session(config: Config, data_path: Path, context: Context) -> Session:
    data = load_prepared(data_path)
    config, spec, future = fit_to_data(config, data)
    source = PairSource(
        data, spec, split="train", prior=config.model.prior, future=future,
        pair_stride=config.data.pair_stride, device=context.device,
    )  # fmt: skip
    networks = dict(
        bones=data.skeleton.bones, mean=torch.from_numpy(data.normaliser.mean),
        std=torch.from_numpy(data.normaliser.std), fields=spec.slices(),
    )  # fmt: skip
    if config.model.kind == "lstm":
        trainer: Trainer = SupervisedTrainer(config, source, context)
    elif config.rollout_training:
        trainer = RolloutTrainer(
            config, source, context, mirror=data.skeleton.mirror, ankles=data.skeleton.ankles,
            wrists=data.skeleton.wrists, angles=angle_triplets(data.skeleton), **networks,
        )  # fmt: skip
    else:
        trainer = AdversarialTrainer(config, source, context, **networks)
    return Session(config, data, spec, source, trainer, context)


def _write_run_files(run: Path, session: Session, data_path: Path) -> None:
    write_bytes_atomic(run / "config.json", session.config.to_json().encode())
    session.data.normaliser.save(run / "normaliser.json")
    write_bytes_atomic(run / "control.json", json.dumps(session.spec.to_dict(), indent=2).encode())
    manifest = session.data.manifest
    info = {k: manifest.get(k) for k in ("source", "data_source", "test_subjects", "counts", "options")}
    where = {
        "prepared": os.path.relpath(Path(data_path).resolve(), run.resolve()),
        "prepared_absolute": str(Path(data_path).resolve()),
    }
    write_bytes_atomic(run / "data.json", json.dumps({**where, **info}, indent=2).encode())


def prepared_path(run: Path) -> Path:
    """The run's training data: stored relative to the run (a moved tree still finds it), and
    absolute (a run moved alone does); old runs stored the path as given."""
    stored = json.loads((Path(run) / "data.json").read_text())
    if "prepared_absolute" not in stored:
        return Path(stored["prepared"])
    relative = Path(run) / stored["prepared"]
    return relative if (relative / "manifest.json").is_file() else Path(stored["prepared_absolute"])


def _payload(session: Session, step: int) -> dict:
    return {
        "step": step,
        "kind": session.trainer.kind,
        "config": session.config.to_dict(),
        "control": session.spec.to_dict(),
        "skeleton": session.data.skeleton.to_dict(),
        "seeds": _seed_bank(session),
        "normaliser": {
            "mean": torch.from_numpy(session.data.normaliser.mean),
            "std": torch.from_numpy(session.data.normaliser.std),
        },
        "trainer": session.trainer.state_dict(),
    }


SEEDS_PER_LABEL = 8


def _seed_bank(session: Session) -> dict:
    """A few normalised training seeds (P, C) and the median fps per value of the first
    control field, and per combination of all control fields (``combined``, keyed
    ``"walk|sad"``), so that a checkpoint alone can generate, with seeds of the very labels
    asked for."""
    source, spec = session.source, session.spec
    field = spec.fields[0]

    def entry(index: np.ndarray) -> dict:
        chosen = index[np.linspace(0, index.size - 1, min(SEEDS_PER_LABEL, index.size)).astype(int)]
        return {
            "prior": source.windows[chosen, : session.config.model.prior].cpu(),
            "labels": [{f: str(source.labels[f][i]) for f in source.labels} for i in chosen],
            "fps": float(np.median(source.fps[index])),
        }

    bank = {}
    for value in spec.vocab[field]:
        index = np.flatnonzero(source.labels[field] == value)
        if index.size:
            bank[value] = entry(index)
    combined = {}
    if len(spec.fields) > 1:
        keys = np.array(["|".join(str(source.labels[f][i]) for f in spec.fields) for i in range(len(source.fps))])
        for key in sorted(set(keys.tolist())):
            combined[key] = entry(np.flatnonzero(keys == key))
    return {"field": field, "values": bank, "fields": list(spec.fields), "combined": combined}


def _broadcast(value, context: Context):
    if context.distributed and dist.is_initialized():
        holder = [value]
        dist.broadcast_object_list(holder, src=0)
        return holder[0]
    return value


def _context(config: Config, alone: bool) -> Context:
    """This process's place in a torchrun launch, or (``alone``) a world of its own: for
    callers that spread whole runs over the ranks (reproduce) instead of one run."""
    if alone:
        return Context(rank=0, world=1, device=select_device(config.train.device, local_rank()))
    return setup(config.train.device)


def train(
    config: Config, data_path: str | Path, out_root: str | Path, *, progress: bool = True, alone: bool = False
) -> Path:
    """Train from scratch into a new numbered run folder under ``out_root``; returns it.

    Example:
        >>> import tempfile, motionsynth
        >>> folder = tempfile.mkdtemp()
        >>> motions = motionsynth.load_many("synthetic:subjects=4,seed=0")
        >>> data = motionsynth.prepare(motions, motionsynth.PrepareOptions(test_fraction=0.25), progress=False)
        >>> prepared = motionsynth.save_prepared(data, f"{folder}/prepared")
        >>> config = motionsynth.Config.from_toml("smoke", ["train.iterations=2"])  # tiny: seconds on a CPU
        >>> run = motionsynth.train(config, prepared, f"{folder}/runs", progress=False)
        >>> run.name, sorted(p.name for p in (run / "checkpoints").iterdir())
        ('00000-smoke', ['checkpoint-2.pt'])
    """
    context = _context(config, alone)
    if config.train.threads:
        torch.set_num_threads(config.train.threads)
    torch.manual_seed(config.train.seed)
    session = _session(config, Path(data_path), context)
    run = None
    if context.main:
        run = new_run_dir(Path(out_root), session.config.name)
        _write_run_files(run, session, Path(data_path))
    run = Path(_broadcast(str(run) if run else None, context))
    _loop(session, run, start=0, progress=progress)
    return run


def resume(run: str | Path, *, iterations: int | None = None, progress: bool = True, alone: bool = False) -> Path:
    """Continue a run from its latest checkpoint (optionally to a new iteration count).

    Example:
        >>> import tempfile, motionsynth
        >>> folder = tempfile.mkdtemp()
        >>> motions = motionsynth.load_many("synthetic:subjects=4,seed=0")
        >>> data = motionsynth.prepare(motions, motionsynth.PrepareOptions(test_fraction=0.25), progress=False)
        >>> prepared = motionsynth.save_prepared(data, f"{folder}/prepared")
        >>> config = motionsynth.Config.from_toml("smoke", ["train.iterations=2"])  # tiny: seconds on a CPU
        >>> run = motionsynth.train(config, prepared, f"{folder}/runs", progress=False)
        >>> again = motionsynth.resume(run, iterations=4, progress=False)
        >>> again == run, sorted(p.name for p in (run / "checkpoints").iterdir())[-1]
        (True, 'checkpoint-4.pt')
    """
    run = Path(run)
    if not (run / "config.json").is_file():
        raise MotionsynthError(f"{run} is not a run folder (no config.json)")
    config = Config.from_dict(json.loads((run / "config.json").read_text()))
    if iterations is not None:
        config = replace(config, train=replace(config.train, iterations=iterations))
    context = _context(config, alone)
    if config.train.threads:
        torch.set_num_threads(config.train.threads)
    data_path = prepared_path(run)
    session = _session(config, data_path, context)
    payload = load_checkpoint(latest_checkpoint(run))
    session.trainer.load_state_dict(payload["trainer"])
    _restore_random(session, payload["trainer"].get("ranks"))
    step = int(payload["step"])
    if context.main:
        _truncate_stats(run / "stats.jsonl", step)
        write_bytes_atomic(run / "config.json", session.config.to_json().encode())
    _loop(session, run, start=step, progress=progress)
    return run


def _truncate_stats(path: Path, step: int) -> None:
    """Drop stats lines logged after the checkpoint we resume from (they will be redone)."""
    if not path.is_file():
        return
    kept = [line for line in path.read_text().splitlines() if line.strip() and _line_step(line) <= step]
    write_bytes_atomic(path, ("\n".join(kept) + "\n" if kept else "").encode())


def _line_step(line: str) -> int:
    try:
        return int(json.loads(line)["iteration"])
    except (ValueError, KeyError, TypeError):
        return 10**12  # a torn last line: drop it


def _loop(session: Session, run: Path, start: int, progress: bool) -> None:
    config, trainer, context = session.config, session.trainer, session.context
    t = config.train
    writer = _tensorboard(run) if context.main and t.tensorboard else None
    bar = tqdm(
        total=t.iterations,
        initial=start,
        desc=f"training {run.name}",
        unit="it",
        disable=not (progress and context.main) or None,
        dynamic_ncols=True,
    )
    plain = None
    if progress and context.main and bar.disable:  # not a terminal (a log file, a pipe): plain lines
        plain = PlainProgress(f"training {run.name}", t.iterations, t.max_seconds)
    window: dict[str, list[float]] = defaultdict(list)
    clock, since = time.perf_counter(), start
    try:
        began = time.perf_counter() - trainer.elapsed
        for iteration in range(start, t.iterations):
            step = iteration + 1
            stats = trainer.iteration(iteration, norms=step % t.log_every == 0)
            trainer.elapsed = time.perf_counter() - began
            last = step == t.iterations or bool(t.max_seconds and trainer.elapsed >= t.max_seconds)
            for k, v in stats.items():
                window[k].append(v)
            bar.update()
            if plain is not None:
                plain.update(step, trainer.elapsed, last)
            if context.main and step % t.log_every == 0:
                now = time.perf_counter()
                line = {
                    "iteration": step,
                    "time": time.time(),
                    "iterations_per_second": (step - since) / (now - clock),
                    "world_size": context.world,
                }
                line.update({k: float(np.mean(v)) for k, v in window.items()})
                line.update(trainer.gammas())
                line.update({f"seconds/{k}": v for k, v in trainer.phase_seconds.items()})
                _append(run / "stats.jsonl", line)
                if writer is not None:
                    for k, v in line.items():
                        if k not in ("iteration", "time"):
                            writer.add_scalar(k, v, step)
                bar.set_postfix(_postfix(line))
                window.clear()
                clock, since = now, step
            if context.distributed and t.max_seconds:  # every rank stops at the same step: rank 0's clock decides
                last = bool(_broadcast(last, context))
            saving = step % t.checkpoint_every == 0 or last
            ranks = _gather_random(session) if saving else None  # every rank takes part
            if context.main and saving:
                payload = _payload(session, step)
                if ranks:
                    payload["trainer"]["ranks"] = ranks
                save_checkpoint(payload, run / "checkpoints" / f"checkpoint-{step}.pt")
                for old in checkpoints(run)[: -t.keep_checkpoints]:
                    old.unlink()
            if context.main and (step % t.sample_every == 0 or last):
                write_samples(session, run / "samples" / f"samples-{step}.npz", step)
            if last:
                break
        if context.distributed:
            _record_replicas(session, run)
    finally:
        bar.close()
        if writer is not None:
            writer.close()


def _gather_random(session: Session) -> list[dict] | None:
    """Every rank's random state (noise generator, torch's global), so that a resumed run
    gives each rank its own noise again; None in a single process."""
    context = session.context
    if not (context.distributed and dist.is_initialized()):
        return None
    mine = {"random": session.trainer.random.get_state(), "torch_random": torch.get_rng_state()}
    gathered = [None] * context.world
    dist.all_gather_object(gathered, mine)
    return gathered


def _restore_random(session: Session, ranks: list[dict] | None) -> None:
    """This rank's own random state from a checkpoint written by :func:`_gather_random`."""
    rank = session.context.rank
    if ranks and rank < len(ranks):
        session.trainer.random.set_state(ranks[rank]["random"])
        torch.set_rng_state(ranks[rank]["torch_random"])


def _record_replicas(session: Session, run: Path) -> None:
    """Every process's parameter checksums in ``replicas.json``: equal when DDP kept the
    replicas in step (each process trains on its own shard of the data)."""
    sums = {
        name: float(sum(p.detach().double().sum() for p in network.parameters()))
        for name, network in session.trainer.networks.items()
    }
    gathered = [None] * session.context.world
    dist.all_gather_object(gathered, sums)
    if session.context.main:
        write_bytes_atomic(
            run / "replicas.json",
            json.dumps({"world_size": session.context.world, "checksums": gathered}, indent=2).encode(),
        )


def _postfix(line: dict) -> dict:
    keys = {"critic/wasserstein": "W", "generator/loss": "G", "classifier/accuracy_real": "acc", "generator/mse": "mse"}
    return {short: f"{line[k]:.3g}" for k, short in keys.items() if k in line}


def _append(path: Path, line: dict) -> None:
    with path.open("a") as stream:
        stream.write(json.dumps(line) + "\n")
        stream.flush()


def _tensorboard(run: Path):
    try:
        from torch.utils.tensorboard import SummaryWriter
    except ImportError:
        raise MotionsynthError(
            "train.tensorboard = true needs the tensorboard package: pip install tensorboard"
        ) from None
    return SummaryWriter(str(run / "tensorboard"))


def sample_seeds(source: PairSource, spec: ControlSpec) -> list[int]:
    """One training window per value of the first control field (the first such window)."""
    field = spec.fields[0]
    values = source.labels[field]
    return [int(np.flatnonzero(values == v)[0]) for v in spec.vocab[field] if (values == v).any()]


def write_samples(session: Session, path: Path, step: int) -> None:
    """Roll the generator out from fixed seeds (one per label value) and save NPZ motions."""
    source, spec = session.source, session.spec
    windows = sample_seeds(source, spec)
    generator = session.trainer.sampling_generator()
    prior = source.windows[windows, : session.config.model.prior]
    control = source.controls[windows]
    noise = torch.Generator().manual_seed(1234)
    size = session.config.model.noise_inputs
    was_training = generator.training
    generator.eval()
    with torch.no_grad():
        future = rollout(
            generator,
            prior,
            control,
            SAMPLE_STEPS,
            (lambda _: torch.randn(len(windows), size, generator=noise).to(prior.device)) if size else None,
        )
    generator.train(was_training)
    sequences = torch.cat([prior, future], 1).cpu().numpy()
    labels = [{f: str(source.labels[f][w]) for f in source.labels} for w in windows]
    motions = pose_sequences_to_motions(
        sequences, session.data.normaliser, session.data.skeleton, fps=[float(source.fps[w]) for w in windows], labels=labels,
        metadata={"run": path.parents[1].name, "step": step, "model": session.config.model.kind, "seed_frames": session.config.model.prior},
    )  # fmt: skip
    path.parent.mkdir(exist_ok=True)
    write_npz(motions, path)


def read_run(run: str | Path, step: int | None = None) -> tuple[Config, Normaliser, ControlSpec, Skeleton, dict]:
    """Everything generation needs from a run, from one checkpoint alone (default: the latest)."""
    path = latest_checkpoint(run) if step is None else Path(run) / "checkpoints" / f"checkpoint-{step}.pt"
    if step is not None and not path.is_file():
        kept = ", ".join(p.stem.removeprefix("checkpoint-") for p in checkpoints(Path(run))) or "none"
        raise MotionsynthError(f"{run} has no checkpoint of iteration {step}; it keeps iterations {kept}")
    payload = load_checkpoint(path)
    config = Config.from_dict(payload["config"])
    normaliser = Normaliser(mean=payload["normaliser"]["mean"].numpy(), std=payload["normaliser"]["std"].numpy())
    return (
        config,
        normaliser,
        ControlSpec.from_dict(payload["control"]),
        Skeleton.from_dict(payload["skeleton"]),
        payload,
    )
