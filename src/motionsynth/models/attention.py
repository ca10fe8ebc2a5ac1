"""SAGAN self-attention over time (Zhang et al. 2019), the paper's Eqs. 1-3."""

from __future__ import annotations

import torch
from torch import nn

from motionsynth.core.errors import check_shape


class SelfAttention1d(nn.Module):
    """``y = gamma * o + x`` over feature maps x (B, C, N); gamma starts at 0 (Eq. 3).

    f, g, h are 1x1 convolutions to C / reduction channels; ``s_ij = f(x_i)^T g(x_j)`` (Eq. 1),
    ``beta_{j,i}`` is the softmax of s over i, and ``o_j = v(sum_i beta_{j,i} h(x_i))`` (Eq. 2)
    with v a 1x1 convolution back to C channels (the paper's W_v in R^{C_bar x C_bar} cannot
    be added to x; SAGAN's own code maps back to C).
    """

    def __init__(self, channels: int, reduction: int = 8) -> None:
        super().__init__()
        inner = max(1, channels // reduction)
        self.channels = channels
        self.f = nn.Conv1d(channels, inner, 1)
        self.g = nn.Conv1d(channels, inner, 1)
        self.h = nn.Conv1d(channels, inner, 1)
        self.v = nn.Conv1d(inner, channels, 1)
        self.gamma = nn.Parameter(torch.zeros(()))

    def attention_map(self, x: torch.Tensor) -> torch.Tensor:
        """(B, N, N) beta with ``beta[:, i, j] = beta_{j,i}``: columns sum to 1."""
        s = torch.bmm(self.f(x).transpose(1, 2), self.g(x))  # (B, N_i, N_j): s_ij
        return torch.softmax(s, dim=1)

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        check_shape("self-attention input", x, (None, self.channels, None))
        o = self.v(torch.bmm(self.h(x), self.attention_map(x)))  # (B, C, N)
        return self.gamma * o + x
