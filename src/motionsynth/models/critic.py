"""The Wasserstein critic: scores a whole (prior, future) sequence."""

from __future__ import annotations

import torch
from torch import nn

from motionsynth.core.errors import check_shape
from motionsynth.models.attention import SelfAttention1d
from motionsynth.models.blocks import conv_block
from motionsynth.models.config import ModelConfig


class Critic(nn.Module):
    """(B, P + F, C) -> (B,) score; self-attention in the second-last layer (paper Fig. 1).

    Strided convolutions halve time twice; the attention block sits on the last feature maps,
    just before the linear scoring layer.
    """

    def __init__(self, config: ModelConfig) -> None:
        super().__init__()
        self.config = config
        h = config.critic_hidden
        self.features = nn.Sequential(
            conv_block(config.channels, h),
            conv_block(h, h, kernel=4, stride=2),
            conv_block(h, 2 * h, kernel=4, stride=2),
        )
        length = config.prior + config.future
        for _ in range(2):
            length = (length + 2 * 2 - 4) // 2 + 1
        self.attention = (
            SelfAttention1d(2 * h, config.attention_reduction) if config.critic_attention else nn.Identity()
        )
        self.score = nn.Linear(2 * h * length, 1)

    def forward(self, motion: torch.Tensor) -> torch.Tensor:
        c = self.config
        check_shape("critic input", motion, (None, c.prior + c.future, c.channels))
        features = self.attention(self.features(motion.transpose(1, 2)))
        return self.score(features.flatten(1)).squeeze(-1)
