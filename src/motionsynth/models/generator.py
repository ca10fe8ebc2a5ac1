"""The Attention WGAN-GP generator (paper Fig. 1): encoder -> bottleneck -> decoder."""

from __future__ import annotations

import torch
from torch import nn

from motionsynth.core.errors import ShapeError, check_shape
from motionsynth.models.attention import SelfAttention1d
from motionsynth.models.blocks import conv_block
from motionsynth.models.config import ModelConfig


class AttentionGenerator(nn.Module):
    """Continues a seed: prior (B, P, C) and control (B, Y) -> future (B, F, C).

    The encoder is a 1-D convolution over the seed's frames, each frame its pose concatenated
    with the control vector, down to a bottleneck code (B, latent). A noise vector (B, noise)
    joins the code there. The decoder maps the code to (B, hidden, F) feature maps, refines
    them with convolutions around a self-attention block, and projects to C channels.
    With ``context`` (the kinematic generator's option) the encoder reads up to that many
    frames before the seed as well, with a channel that marks which frames are there: a call
    given P frames (a real seed) sees zeros before them, marked absent.
    """

    def __init__(self, config: ModelConfig) -> None:
        super().__init__()
        self.config = config
        c, h = config, config.hidden
        self.encoder = nn.Sequential(
            conv_block(c.channels + c.control + (1 if c.context else 0), h),
            conv_block(h, h),
            conv_block(h, 2 * h, kernel=4, stride=2),
        )
        encoded = (c.prior + c.context + 2 * 2 - 4) // 2 + 1
        self.bottleneck = nn.Sequential(nn.Flatten(), nn.Linear(2 * h * encoded, c.latent), nn.LeakyReLU(0.2))
        self.expand = nn.Linear(c.latent + c.noise, h * c.future)
        self.decoder_in = conv_block(h, h)
        self.attention = SelfAttention1d(h, c.attention_reduction) if c.attention else nn.Identity()
        self.decoder_out = nn.Sequential(conv_block(h, h), nn.Conv1d(h, c.channels, 3, padding=1))

    def encode(self, prior: torch.Tensor, control: torch.Tensor) -> torch.Tensor:
        """(B, P, C), or (B, P + up to context, C), and (B, Y) -> bottleneck code (B, latent)."""
        c = self.config
        check_shape("prior", prior, (None, c.prior if not c.context else None, c.channels))
        if not c.prior <= prior.shape[1] <= c.prior + c.context:
            raise ShapeError(f"prior must have {c.prior} to {c.prior + c.context} frames, got {prior.shape[1]}")
        check_shape("control", control, (prior.shape[0], c.control))
        frames = torch.cat([prior, control[:, None, :].expand(-1, prior.shape[1], -1)], dim=-1)
        if c.context:  # frames there marked 1; the absent ones before them zeros, marked 0
            frames = torch.cat([frames, frames.new_ones(*frames.shape[:2], 1)], dim=-1)
            frames = nn.functional.pad(frames, (0, 0, c.prior + c.context - prior.shape[1], 0))
        return self.bottleneck(self.encoder(frames.transpose(1, 2)))

    def noise_input(self, prior: torch.Tensor, noise: torch.Tensor | None) -> torch.Tensor | None:
        """The noise of one call, checked: (B, config.noise_inputs), zeros where None is given;
        None when the network takes no noise."""
        size = self.config.noise_inputs
        if not size:
            return None
        if noise is None:
            return torch.zeros(len(prior), size, device=prior.device, dtype=prior.dtype)
        check_shape("noise", noise, (prior.shape[0], size))
        return noise

    def forward(self, prior: torch.Tensor, control: torch.Tensor, noise: torch.Tensor | None = None) -> torch.Tensor:
        """(B, P, C), (B, Y), noise (B, noise) or None (zeros) -> future (B, F, C)."""
        c = self.config
        code = self.encode(prior, control)
        noise = self.noise_input(prior, noise)
        if noise is not None:
            code = torch.cat([code, noise], dim=-1)
        features = self.expand(code).view(-1, c.hidden, c.future)  # (B, H, F)
        features = self.attention(self.decoder_in(features))
        future = self.decoder_out(features).transpose(1, 2)  # (B, F, C)
        return future + prior[:, -1:, :] if c.residual else future
