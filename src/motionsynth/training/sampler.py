"""Batches of training pairs: sharded across ranks, reshuffled every epoch, resumable; optionally
drawn so that rarer classes come up more often (``train.balance``)."""

from __future__ import annotations

import numpy as np
import torch

from motionsynth.core.errors import TrainingError


class ShardedSampler:
    """Draws batches of example indices without replacement within an epoch.

    Each epoch's permutation comes from ``seed + epoch`` and rank r takes every world-th
    element from position r (as torch's DistributedSampler does), so ranks see disjoint data.
    The state (epoch, cursor) goes into checkpoints: a resumed run draws the same batches.

    With ``weights`` (one per example), an epoch is instead ``size`` draws with replacement in
    proportion to them, from the same seed: what ``train.balance`` uses to show every class
    about as often whatever its share of the data.
    """

    def __init__(
        self,
        size: int,
        batch_size: int,
        *,
        seed: int = 0,
        rank: int = 0,
        world: int = 1,
        weights: torch.Tensor | None = None,
    ) -> None:
        if weights is not None and weights.shape != (size,):
            raise TrainingError(f"the sampler has {size} examples but {tuple(weights.shape)} weights")
        self.weights = weights
        shard = size // world
        if shard < batch_size:
            raise TrainingError(
                f"the training data has {size} examples ({shard} per process); a batch needs {batch_size}: "
                "lower train.batch_size or data.pair_stride, or use more data"
            )
        self.size, self.batch_size, self.seed, self.rank, self.world = size, batch_size, seed, rank, world
        self.epoch, self.cursor = 0, 0
        self._order = self._permutation()

    def _permutation(self) -> torch.Tensor:
        generator = torch.Generator().manual_seed(self.seed + self.epoch)
        if self.weights is None:
            order = torch.randperm(self.size, generator=generator)
        else:
            order = torch.multinomial(self.weights, self.size, replacement=True, generator=generator)
        return order[self.rank : (self.size // self.world) * self.world : self.world]

    def next(self) -> torch.Tensor:
        """(batch_size,) int64 indices."""
        if self.cursor + self.batch_size > len(self._order):
            self.epoch, self.cursor = self.epoch + 1, 0
            self._order = self._permutation()
        batch = self._order[self.cursor : self.cursor + self.batch_size]
        self.cursor += self.batch_size
        return batch

    def state_dict(self) -> dict:
        return {"epoch": self.epoch, "cursor": self.cursor}

    def load_state_dict(self, state: dict) -> None:
        self.epoch, self.cursor = int(state["epoch"]), int(state["cursor"])
        self._order = self._permutation()


def class_weights(classes: np.ndarray, power: float) -> torch.Tensor:
    """Per-example weights count(class) ** -power: 0 keeps the data's proportions, 1 draws every
    class equally often, 0.5 in proportion to the square root of its count."""
    _, inverse, counts = np.unique(classes, return_inverse=True, return_counts=True)
    return torch.from_numpy(counts[inverse].astype(np.float64) ** -power)
