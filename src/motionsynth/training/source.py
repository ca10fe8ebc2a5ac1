"""Training pairs on the training device: normalised windows and (window, offset) index."""

from __future__ import annotations

import numpy as np
import torch

from motionsynth.data.dataset import ControlSpec
from motionsynth.data.prepare import PreparedData


class PairSource:
    """(prior, future, control) batches gathered from windows kept whole on the device.

    Keeping (N, W, C) windows and gathering each batch avoids materialising every pair (at a
    pair stride of 5 that would be 16x the windows' memory) and a DataLoader's per-item cost.
    """

    def __init__(
        self,
        data: PreparedData,
        spec: ControlSpec,
        *,
        split: str,
        prior: int,
        future: int,
        pair_stride: int,
        device: torch.device,
    ) -> None:
        index = data.select(split)
        windows = data.normaliser.transform(data.windows[index]).reshape(len(index), data.windows.shape[1], -1)
        controls = np.stack([spec.encode({f: data.labels[f][i] for f in spec.fields}) for i in index])
        self.windows = torch.from_numpy(windows).to(device)
        self.controls = torch.from_numpy(controls).to(device)
        self.subjects = data.subjects[index]
        self.fps = data.fps[index]
        self.labels = {f: data.labels[f][index] for f in data.labels}
        self.prior, self.future = prior, future
        offsets = torch.arange(0, windows.shape[1] - prior - future + 1, pair_stride)
        self.pairs = torch.cartesian_prod(torch.arange(len(index)), offsets).to(device)  # (pairs, 2)
        self.span = torch.arange(prior + future, device=device)

    def __len__(self) -> int:
        return len(self.pairs)

    @property
    def channels(self) -> int:
        return int(self.windows.shape[-1])

    def batch(self, indices: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor, torch.Tensor]:
        """prior (B, P, C), future (B, F, C), control (B, Y) for pair indices (B,)."""
        pairs = self.pairs[indices.to(self.pairs.device)]
        frames = self.windows[pairs[:, :1], pairs[:, 1:] + self.span]  # (B, P + F, C)
        return frames[:, : self.prior], frames[:, self.prior :], self.controls[pairs[:, 0]]
