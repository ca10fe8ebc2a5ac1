"""Building blocks shared by the networks."""

from __future__ import annotations

from torch import nn


def layer_norm(channels: int) -> nn.Module:
    """Layer normalisation over (channels, time) of each sample, with a per-channel affine.

    GroupNorm with one group is exactly that; it never mixes samples, which the per-sample
    gradient penalty needs (the paper's reason to avoid BatchNorm).
    """
    return nn.GroupNorm(1, channels)


def conv_block(inputs: int, outputs: int, kernel: int = 3, stride: int = 1) -> nn.Sequential:
    """Conv1d -> layer norm -> LeakyReLU(0.2); 'same' padding for odd kernels at stride 1."""
    return nn.Sequential(
        nn.Conv1d(inputs, outputs, kernel, stride=stride, padding=kernel // 2),
        layer_norm(outputs),
        nn.LeakyReLU(0.2),
    )
