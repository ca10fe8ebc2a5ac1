"""Control vectors and the torch Dataset of (prior, future, control) training pairs."""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass

import numpy as np
import torch
from torch.utils.data import Dataset

from motionsynth.core.errors import DataError, LabelError

PRIOR_FRAMES = 25
FUTURE_FRAMES = 25


@dataclass(frozen=True)
class ControlSpec:
    """The control vector: one-hot fields concatenated in ``fields`` order (docs/deviations.md).

    ``vocab[field]`` lists that field's values in one-hot order.
    """

    fields: tuple[str, ...]
    vocab: Mapping[str, tuple[str, ...]]

    def __post_init__(self) -> None:
        if not self.fields:
            raise LabelError("a control vector needs at least one label field")
        missing = [f for f in self.fields if f not in self.vocab]
        if missing:
            raise LabelError(
                f"unknown label field {', '.join(map(repr, missing))}; known fields: {', '.join(sorted(self.vocab))}"
            )

    @property
    def size(self) -> int:
        return sum(len(self.vocab[f]) for f in self.fields)

    def slices(self) -> dict[str, slice]:
        """Where each field's one-hot block sits in the vector."""
        out, start = {}, 0
        for f in self.fields:
            out[f] = slice(start, start + len(self.vocab[f]))
            start += len(self.vocab[f])
        return out

    def index(self, field: str, value: str) -> int:
        values = self.vocab[field]
        if value not in values:
            raise LabelError(f"unknown {field} {value!r}; valid {field}s: {', '.join(values)}")
        return values.index(value)

    def encode(self, labels: Mapping[str, str]) -> np.ndarray:
        """(Y,) float32 one-hot vector for one motion's labels."""
        vector = np.zeros(self.size, dtype=np.float32)
        for f, block in self.slices().items():
            if f not in labels:
                raise LabelError(f"motion has no {f!r} label; it has {', '.join(sorted(labels)) or 'none'}")
            vector[block.start + self.index(f, str(labels[f]))] = 1.0
        return vector

    def to_dict(self) -> dict:
        return {"fields": list(self.fields), "vocab": {f: list(v) for f, v in self.vocab.items()}}

    @classmethod
    def from_dict(cls, data: dict) -> ControlSpec:
        return cls(fields=tuple(data["fields"]), vocab={f: tuple(v) for f, v in data["vocab"].items()})


class PairDataset(Dataset):
    """(prior, future) pairs cut from normalised windows.

    Each item is a dict: ``prior`` (P, C) and ``future`` (F, C) float32 tensors with C = 3J,
    ``control`` (Y,) float32, ``window`` and ``offset`` (ints), ``subject`` (str). Pairs start
    every ``pair_stride`` frames inside each window.
    """

    def __init__(
        self,
        windows: np.ndarray,
        controls: np.ndarray,
        subjects: Sequence[str],
        *,
        prior: int = PRIOR_FRAMES,
        future: int = FUTURE_FRAMES,
        pair_stride: int = 25,
    ) -> None:
        windows = np.asarray(windows, dtype=np.float32)
        if windows.ndim == 4:
            windows = windows.reshape(*windows.shape[:2], -1)
        if windows.ndim != 3:
            raise DataError(f"windows must be (N, T, C) or (N, T, J, 3), got {windows.shape}")
        count, length, _ = windows.shape
        if len(controls) != count or len(subjects) != count:
            raise DataError(f"{count} windows but {len(controls)} controls and {len(subjects)} subjects")
        if prior < 1 or future < 1 or prior + future > length:
            raise DataError(f"prior {prior} + future {future} frames do not fit {length}-frame windows")
        if pair_stride < 1:
            raise DataError(f"pair stride must be positive, got {pair_stride}")
        self.windows = torch.from_numpy(windows)
        self.controls = torch.as_tensor(np.asarray(controls, dtype=np.float32))
        self.subjects = list(subjects)
        self.prior, self.future = prior, future
        offsets = np.arange(0, length - prior - future + 1, pair_stride)
        self.index = [(w, int(o)) for w in range(count) for o in offsets]

    def __len__(self) -> int:
        return len(self.index)

    def __getitem__(self, item: int) -> dict:
        window, offset = self.index[item]
        frames = self.windows[window, offset : offset + self.prior + self.future]
        return {
            "prior": frames[: self.prior],
            "future": frames[self.prior :],
            "control": self.controls[window],
            "window": window,
            "offset": offset,
            "subject": self.subjects[window],
        }


def pose_sequences_to_motions(
    sequences: np.ndarray,
    normaliser,
    skeleton,
    *,
    fps: float | Sequence[float],
    labels: Sequence[Mapping[str, str]],
    source: str = "generated",
    metadata: Mapping | None = None,
    subjects: Sequence[str | None] | None = None,
) -> list:
    """Normalised (N, T, C) pose sequences back to Motions in metres (canonical frame)."""
    from motionsynth.core.motion import Motion

    sequences = np.asarray(sequences, dtype=np.float32)
    positions = normaliser.inverse(sequences).reshape(sequences.shape[0], sequences.shape[1], -1, 3)
    rates = [fps] * len(positions) if np.isscalar(fps) else list(fps)
    return [
        Motion(
            positions=p,
            fps=float(rate),
            skeleton=skeleton,
            labels=dict(label),
            subject=None if subjects is None else subjects[i],
            source=source,
            metadata=dict(metadata or {}),
        )
        for i, (p, rate, label) in enumerate(zip(positions, rates, labels))
    ]
