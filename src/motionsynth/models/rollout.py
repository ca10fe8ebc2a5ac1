"""Autoregression: the generator's own output becomes its next seed."""

from __future__ import annotations

from collections.abc import Callable

import torch
from torch import nn


def rollout(
    generator: nn.Module,
    seed: torch.Tensor,
    control: torch.Tensor,
    steps: int,
    noise: Callable[[int], torch.Tensor | None] | None = None,
    correct: Callable[[torch.Tensor], torch.Tensor] | None = None,
) -> torch.Tensor:
    """Continue ``seed`` (B, P, C) for ``steps`` generator calls; returns (B, steps * F, C).

    Each call's input is the last P frames so far (seed, then generated), or the last P plus up
    to ``model.context`` frames where the generator reads earlier frames too, so a rollout
    equals the same calls made one at a time. ``control`` is (B, Y), or (B, steps, Y) for a control
    per call (a timeline of actions). ``noise(step)`` gives each call's noise (or None);
    ``correct(future)``, if given, replaces each call's output before it is kept and fed back.
    """
    prior_frames = generator.config.prior + generator.config.context
    history = seed
    pieces = []
    for step in range(steps):
        now = control[:, step] if control.dim() == 3 else control
        future = generator(history[:, -prior_frames:], now, None if noise is None else noise(step))
        future = future if correct is None else correct(future)
        pieces.append(future)
        history = torch.cat([history[:, -prior_frames:], future], dim=1)
    return torch.cat(pieces, dim=1)


class Rollout(nn.Module):
    """A generator rolled out for ``steps`` calls as one module, so that one forward covers
    every chunk (what DistributedDataParallel needs to average the gradients of all of them).

    ``forward(seed (B, P, C), control (B, Y), noise (B, steps, N) or None) -> (B, steps * F, C)``.
    """

    def __init__(self, generator: nn.Module, steps: int) -> None:
        super().__init__()
        self.generator, self.steps = generator, steps

    def forward(self, seed: torch.Tensor, control: torch.Tensor, noise: torch.Tensor | None = None) -> torch.Tensor:
        return rollout(
            self.generator, seed, control, self.steps, None if noise is None else (lambda step: noise[:, step])
        )
