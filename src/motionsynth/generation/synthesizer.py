"""Load a run's generator from its checkpoint alone and roll it out."""

from __future__ import annotations

from collections.abc import Mapping
from pathlib import Path

import numpy as np
import torch

from motionsynth.core.errors import LabelError
from motionsynth.data.dataset import pose_sequences_to_motions
from motionsynth.models import build_generator, rollout
from motionsynth.training.distributed import select_device
from motionsynth.training.run import read_run


class Synthesizer:
    """A trained generator with its normaliser, control vocabulary and skeleton."""

    def __init__(self, run: str | Path, device: str = "cpu", step: int | None = None) -> None:
        self.run = Path(run)
        self.config, self.normaliser, self.spec, self.skeleton, payload = read_run(self.run, step)
        self.payload = payload
        self.step = int(payload["step"])
        self.device = select_device(device)
        self.generator = build_generator(self.config.model).to(self.device)
        networks = payload["trainer"]["networks"]
        self.generator.load_state_dict(networks.get("generator_ema", networks["generator"]))
        self.generator.eval()

    @classmethod
    def from_run(cls, run: str | Path, device: str = "cpu", step: int | None = None) -> Synthesizer:
        """The run's generator at its latest checkpoint (or at ``step``)."""
        return cls(run, device, step)

    def control(self, labels: Mapping[str, str]) -> np.ndarray:
        """(Y,) one-hot control for labels such as {"action": "walk"}; unknown ones list the valid."""
        missing = [f for f in self.spec.fields if f not in labels]
        if missing:
            raise LabelError(
                f"this run is conditioned on {', '.join(self.spec.fields)}; give {', '.join(missing)} too (valid {missing[0]}s: {', '.join(self.spec.vocab[missing[0]])})"
            )
        return self.spec.encode(labels)

    def continue_normalised(self, prior: np.ndarray, control: np.ndarray, steps: int, seed: int = 0) -> np.ndarray:
        """Normalised seeds (B, P, C) and controls (B, Y) -> (B, steps * F, C) generated frames."""
        noise_size = self.config.model.noise if self.config.model.kind != "lstm" else 0
        generator = torch.Generator().manual_seed(seed)
        prior_t = torch.as_tensor(prior, dtype=torch.float32, device=self.device)
        control_t = torch.as_tensor(control, dtype=torch.float32, device=self.device)
        noise = (
            (lambda _: torch.randn(len(prior_t), noise_size, generator=generator).to(self.device))
            if noise_size
            else None
        )
        with torch.no_grad():
            return rollout(self.generator, prior_t, control_t, steps, noise).cpu().numpy()

    def to_motions(self, sequences: np.ndarray, labels: list[dict], fps: list[float], **metadata) -> list:
        """Normalised (B, T, C) -> Motions in metres, with model, run and step in metadata."""
        info = {"model": self.config.model.kind, "run": str(self.run), "step": self.step, **metadata}
        return pose_sequences_to_motions(
            sequences, self.normaliser, self.skeleton, fps=fps, labels=labels, metadata=info
        )
