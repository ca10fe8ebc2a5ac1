"""Autoregressive generation of any length from a trained run."""

from motionsynth.generation.synthesizer import Synthesizer

__all__ = ["Synthesizer"]
