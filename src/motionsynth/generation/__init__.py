"""Autoregressive generation of any length from a trained run."""

from motionsynth.generation.synthesizer import Synthesizer, generate_for_windows

__all__ = ["Synthesizer", "generate_for_windows"]
