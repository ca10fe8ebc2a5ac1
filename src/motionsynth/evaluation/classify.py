"""Training many small action classifiers: one by one, or all folds at once as one batched model.

A protocol (leave-one-subject-out, stratified 10-fold, data scarcity) trains one
:class:`~motionsynth.models.MotionCNN` per fold and training set: hundreds of tiny models whose
one-at-a-time training leaves two cores mostly idle in Python overhead. :func:`train_batched`
stacks many models into one network of grouped convolutions
(:class:`~motionsynth.models.recognition.StackedMotionCNN`), runs it on a (models, batch, T, C)
tensor and updates it with one Adam. (``torch.func.vmap`` over stacked parameters was tried
first: 2.4x faster than one by one, against 3.9x for grouped convolutions, on 30 models.) Adam is elementwise
and each model's loss depends on its own parameters only, so this is the same computation (up to the
order of floating-point sums) as :func:`train_sequential`, which exists to prove it (tests) and to time
it (benchmarks).

Every model's initial weights, input standardisation (its own training clips' per-channel mean
and spread) and sequence of minibatches depend only on its :class:`Task`, never on which other
models share its batch.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
import torch
import torch.nn.functional as F

from motionsynth.core.errors import ConfigError, DataError
from motionsynth.core.progress import Bar, track
from motionsynth.models import MotionCNN
from motionsynth.models.recognition import StackedMotionCNN


@dataclass(frozen=True)
class ClassifierConfig:
    """How each classifier is trained: a fixed number of Adam steps on minibatches."""

    steps: int = 300
    batch_size: int = 64
    lr: float = 0.002
    hidden: int = 48
    features: int = 64
    chunk: int = 64  # models trained together at most (memory bound)

    def __post_init__(self) -> None:
        for name in ("steps", "batch_size", "hidden", "features", "chunk"):
            if not isinstance(getattr(self, name), int) or getattr(self, name) < 1:
                raise ConfigError(
                    f"classifier.{name} must be a whole number of at least 1, got {getattr(self, name)!r}"
                )
        if not self.lr > 0:
            raise ConfigError(f"classifier.lr must be positive, got {self.lr!r}")


@dataclass(frozen=True)
class Task:
    """One classifier: training and test clip indices into a shared pool, and its seed."""

    name: str
    train: np.ndarray
    test: np.ndarray
    seed: int


class Pool:
    """Clips (N, T, C) float32 with integer labels (N,), and per-clip sums for fast statistics."""

    def __init__(self, clips: np.ndarray, labels: np.ndarray, classes: Sequence[str]) -> None:
        if clips.ndim != 3 or len(clips) != len(labels):
            raise DataError(f"clips must be (N, T, C) with one label each, got {clips.shape} and {len(labels)} labels")
        self.clips = torch.as_tensor(np.ascontiguousarray(clips, dtype=np.float32))
        self.labels = torch.as_tensor(np.asarray(labels, dtype=np.int64))
        self.classes = tuple(classes)
        sums, squares = [], []
        for start in range(0, len(self.clips), 4096):  # float64 in chunks: no pool-sized temporary
            c64 = self.clips[start : start + 4096].double()
            sums.append(c64.sum(dim=1))
            squares.append((c64 * c64).sum(dim=1))
        self._sum = torch.cat(sums) if sums else torch.zeros(0, clips.shape[2], dtype=torch.float64)  # (N, C)
        self._squares = torch.cat(squares) if squares else torch.zeros_like(self._sum)

    def standardiser(self, index: np.ndarray) -> tuple[torch.Tensor, torch.Tensor]:
        """Per-channel mean and spread over the frames of clips ``index`` (spread floored)."""
        idx = torch.as_tensor(index)
        frames = len(idx) * self.clips.shape[1]
        mean = self._sum[idx].sum(dim=0) / frames
        var = self._squares[idx].sum(dim=0) / frames - mean * mean
        return mean.float(), var.clamp_min(1e-6).sqrt().float()


def minibatches(task: Task, steps: int, batch: int) -> np.ndarray:
    """(steps, batch) training indices: shuffled passes over the task's training clips."""
    if len(task.train) == 0:
        raise DataError(f"classifier task {task.name!r} has no training clips")
    rng = np.random.default_rng(task.seed)
    needed = steps * batch
    passes = [rng.permutation(task.train) for _ in range(-(-needed // len(task.train)))]
    return np.concatenate(passes)[:needed].reshape(steps, batch)


def new_model(task: Task, pool: Pool, config: ClassifierConfig) -> MotionCNN:
    torch.manual_seed(task.seed)
    return MotionCNN(pool.clips.shape[2], len(pool.classes), config.hidden, config.features)


def train_sequential(
    pool: Pool, tasks: Sequence[Task], config: ClassifierConfig, progress: bool = False
) -> list[np.ndarray]:
    """Train each task's model alone; returns each task's predicted labels on its test clips."""
    predictions = []
    for task in track(tasks, "classifiers", "model", progress):
        model, mean, std = _fit(pool, task, config)
        predictions.append(_predict(model, pool, task, mean, std))
    return predictions


def _fit(pool: Pool, task: Task, config: ClassifierConfig) -> tuple[MotionCNN, torch.Tensor, torch.Tensor]:
    """One model trained alone on its task; with its input standardisation."""
    model = new_model(task, pool, config)
    mean, std = pool.standardiser(task.train)
    optimiser = torch.optim.Adam(model.parameters(), lr=config.lr)
    for index in minibatches(task, config.steps, config.batch_size):
        index = torch.as_tensor(index)
        loss = F.cross_entropy(model((pool.clips[index] - mean) / std), pool.labels[index])
        optimiser.zero_grad(set_to_none=True)
        loss.backward()
        optimiser.step()
    return model, mean, std


def train_batched(
    pool: Pool, tasks: Sequence[Task], config: ClassifierConfig, progress: bool = False, desc: str = "classifiers"
) -> list[np.ndarray]:
    """Train the tasks' models together, ``config.chunk`` at a time; same results as sequential."""
    predictions: list[np.ndarray] = []
    chunks = [tasks[i : i + config.chunk] for i in range(0, len(tasks), config.chunk)]
    bar = Bar(len(chunks) * config.steps, desc, "step", progress)
    for chunk in chunks:
        predictions.extend(_train_chunk(pool, chunk, config, bar))
    bar.close()
    return predictions


def _train_chunk(pool: Pool, tasks: Sequence[Task], config: ClassifierConfig, bar) -> list[np.ndarray]:
    stacked = StackedMotionCNN([new_model(t, pool, config) for t in tasks])
    stats = [pool.standardiser(t.train) for t in tasks]
    mean = torch.stack([m for m, _ in stats])[:, None, None]  # (M, 1, 1, C)
    std = torch.stack([s for _, s in stats])[:, None, None]
    index = torch.as_tensor(np.stack([minibatches(t, config.steps, config.batch_size) for t in tasks], axis=1))
    optimiser = torch.optim.Adam(stacked.parameters(), lr=config.lr)
    for step in range(config.steps):
        idx = index[step]  # (M, B)
        logits = stacked((pool.clips[idx] - mean) / std)  # (M, B, K)
        losses = F.cross_entropy(logits.flatten(0, 1), pool.labels[idx].flatten(), reduction="none")
        loss = losses.view(idx.shape).mean(dim=1).sum()  # each model's mean loss; gradients stay apart
        optimiser.zero_grad(set_to_none=True)
        loss.backward()
        optimiser.step()
        bar.update(1)
    return [_predict(stacked.model(i), pool, task, *stats[i]) for i, task in enumerate(tasks)]


def _predict(forward, pool: Pool, task: Task, mean: torch.Tensor, std: torch.Tensor) -> np.ndarray:
    with torch.no_grad():
        parts = [
            forward((pool.clips[torch.as_tensor(task.test[i : i + 2048])] - mean) / std).argmax(dim=-1)
            for i in range(0, len(task.test), 2048)
        ]
    return torch.cat(parts).numpy() if parts else np.zeros(0, dtype=np.int64)


def fit_one(pool: Pool, train: np.ndarray, config: ClassifierConfig, seed: int = 0):
    """One trained model and its standardiser, e.g. the recognition network of the metrics."""
    model, mean, std = _fit(pool, Task("recogniser", np.asarray(train), np.zeros(0, dtype=np.int64), seed), config)
    model.eval()
    return model, mean, std


def class_indices(values: Sequence[str]) -> tuple[list[str], np.ndarray]:
    """The sorted distinct ``values`` and each value's index among them."""
    classes = sorted(set(np.asarray(values).tolist()))
    lookup = {c: i for i, c in enumerate(classes)}
    return classes, np.array([lookup[v] for v in np.asarray(values).tolist()], dtype=np.int64)


def flat_clips(positions: np.ndarray) -> np.ndarray:
    """(N, T, J, 3) -> (N, T, 3J): the classifiers' input layout."""
    return positions.reshape(*positions.shape[:2], -1)
