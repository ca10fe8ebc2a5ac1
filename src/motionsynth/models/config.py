"""The shape of every network, one frozen dataclass stored in every checkpoint."""

from __future__ import annotations

from dataclasses import dataclass


@dataclass(frozen=True)
class ModelConfig:
    """Sizes and switches of the generator, critic and control classifier.

    ``channels`` (C = 3J) and ``control`` (Y) come from the data; ``prior`` and ``future`` are
    the paper's T = 25 frames. ``attention=False`` is the WGAN-GP ablation; ``noise`` is the
    size of the noise vector at the bottleneck (0 = the deterministic literal model, NOTES.md
    point 4); ``residual=True`` makes the generator predict offsets from the last seed frame.
    """

    kind: str = "attention"
    channels: int = 45
    control: int = 4
    prior: int = 25
    future: int = 25
    hidden: int = 128
    latent: int = 256
    noise: int = 16
    attention: bool = True
    residual: bool = False
    critic_hidden: int = 128
    critic_attention: bool = True
    classifier_hidden: int = 64
    lstm_hidden: int = 256
    lstm_layers: int = 2
    attention_reduction: int = 8
