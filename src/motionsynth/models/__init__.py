"""Pure networks: they know tensor shapes, nothing of files, devices or data sets.

Tensors are (B, T, C) with C = 3J pose channels (docs/conventions.md); controls are (B, Y).
"""

from motionsynth.models.attention import SelfAttention1d
from motionsynth.models.classifier import ControlClassifier
from motionsynth.models.config import ModelConfig
from motionsynth.models.critic import Critic
from motionsynth.models.generator import AttentionGenerator
from motionsynth.models.kinematic import KinematicGenerator, SequenceCritic
from motionsynth.models.lstm import LSTMGenerator
from motionsynth.models.recognition import MotionCNN
from motionsynth.models.rollout import Rollout, rollout

__all__ = [
    "AttentionGenerator",
    "ControlClassifier",
    "Critic",
    "KinematicGenerator",
    "LSTMGenerator",
    "ModelConfig",
    "MotionCNN",
    "Rollout",
    "SelfAttention1d",
    "SequenceCritic",
    "build_generator",
    "rollout",
]


def build_generator(config: ModelConfig):
    """The generator a config names: ``"attention"`` (the paper's), ``"kinematic"`` (the
    improved, skeleton-exact one) or ``"lstm"`` (baseline)."""
    if config.kind == "attention":
        return AttentionGenerator(config)
    if config.kind == "kinematic":
        return KinematicGenerator(config)
    if config.kind == "lstm":
        return LSTMGenerator(config)
    raise ValueError(f"unknown generator kind {config.kind!r}; valid: attention, kinematic, lstm")
