"""The ControlGAN classifier: predicts the control label of a future window."""

from __future__ import annotations

import torch
from torch import nn

from motionsynth.core.errors import check_shape
from motionsynth.models.blocks import conv_block
from motionsynth.models.config import ModelConfig


class ControlClassifier(nn.Module):
    """(B, F, C) -> (B, Y) logits; one softmax per one-hot field of the control vector."""

    def __init__(self, config: ModelConfig) -> None:
        super().__init__()
        self.config = config
        h = config.classifier_hidden
        self.features = nn.Sequential(
            conv_block(config.channels, h),
            conv_block(h, 2 * h, kernel=4, stride=2),
            conv_block(2 * h, 2 * h),
        )
        self.logits = nn.Linear(2 * h, config.control)

    def embed(self, future: torch.Tensor) -> torch.Tensor:
        """(B, F, C) -> (B, 2 x classifier_hidden): the features the logits are read from,
        averaged over time."""
        check_shape("classifier input", future, (None, self.config.future, self.config.channels))
        return self.features(future.transpose(1, 2)).mean(dim=-1)

    def forward(self, future: torch.Tensor) -> torch.Tensor:
        return self.logits(self.embed(future))
