"""The posterior encoder of the encoded-noise term (``loss.reconstruction``): the cVAE-GAN
half of BicycleGAN (Zhu et al., "Toward Multimodal Image-to-Image Translation", NeurIPS 2017).

It reads a real window (seed and every chunk after it) with its control vector and gives, per
chunk, the mean and log-variance of a Gaussian over the generator's bottleneck noise. The
trainer draws that chunk's noise from it, asks the rollout to rebuild the real window and keeps
the Gaussian near the one the generator samples from (the standard normal, or with
``model.learned_prior`` the Gaussian the generator learns from each seed), so each real future
of a seed has noise that reaches it. Used in training only; sampling draws from the prior.
"""

from __future__ import annotations

import torch
from torch import nn

from motionsynth.core.errors import check_shape
from motionsynth.models.blocks import conv_block
from motionsynth.models.config import ModelConfig


class PosteriorEncoder(nn.Module):
    """(B, P + K F, C), (B, Y) -> (B, K, noise) means and (B, K, noise) log-variances."""

    def __init__(self, config: ModelConfig, chunks: int) -> None:
        super().__init__()
        if not config.noise:
            raise ValueError("the posterior encoder needs model.noise > 0")
        self.config, self.chunks = config, chunks
        h = config.hidden
        self.features = nn.Sequential(
            conv_block(config.channels + config.control, h, kernel=5),
            conv_block(h, h, kernel=5),
        )
        self.out = nn.Linear(h, 2 * config.noise)

    def forward(self, window: torch.Tensor, control: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
        c = self.config
        frames = c.prior + self.chunks * c.future
        check_shape("posterior encoder input", window, (None, frames, c.channels))
        x = torch.cat([window, control[:, None].expand(-1, frames, -1).to(window.dtype)], dim=-1)
        features = self.features(x.transpose(1, 2))[..., c.prior :]  # (B, h, K F): the chunks' frames
        pooled = features.reshape(*features.shape[:2], self.chunks, c.future).mean(dim=-1).transpose(1, 2)
        mean, log_variance = self.out(pooled).chunk(2, dim=-1)
        return mean, log_variance.clamp(-8.0, 4.0)


def kl_to_standard_normal(mean: torch.Tensor, log_variance: torch.Tensor) -> torch.Tensor:
    """KL(N(mean, exp(log_variance)) || N(0, I)) summed over the last dimension: (..., n) -> (...)."""
    zero = torch.zeros_like(mean)
    return kl_between(mean, log_variance, zero, zero)


def kl_between(mean, log_variance, prior_mean, prior_log_variance) -> torch.Tensor:
    """KL(N(mean, exp(log_variance)) || N(prior_mean, exp(prior_log_variance))) of diagonal
    Gaussians, summed over the last dimension: (..., n) -> (...)."""
    ratio = (log_variance - prior_log_variance).exp()
    spread = (mean - prior_mean).square() / prior_log_variance.exp()
    return 0.5 * (ratio + spread - 1.0 - (log_variance - prior_log_variance)).sum(dim=-1)
