"""Per-channel centre-mean unit-variance normalisation, fitted on training data only."""

from __future__ import annotations

import json
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from motionsynth.core.atomic import write_bytes_atomic
from motionsynth.core.errors import DataError, MotionFormatError

# Channels flatter than 1 mm (the canonical pelvis x and y are exactly 0) are scaled as if
# their spread were 1 mm: a unit error in normalised space then costs 1 mm in metres, not 1 m.
MIN_STD = 1e-3
CHUNK_ROWS = 65536


@dataclass(frozen=True)
class Normaliser:
    """``(x - mean) / std`` per channel; channels are the flattened (J, 3) coordinates (C = 3J)."""

    mean: np.ndarray  # (C,)
    std: np.ndarray  # (C,)

    @classmethod
    def fit(cls, data: np.ndarray) -> Normaliser:
        """Fit on (..., T, J, 3) or (..., C) training data; all leading axes are pooled.

        Sums are accumulated in float64 over chunks of rows (shifted by the first row for
        numerical stability) instead of converting the whole array: a full float64 copy of a
        data set is hundreds of MB of fresh memory, slow to touch on small machines.
        """
        data = np.asarray(data)
        if data.size == 0:
            raise DataError("cannot fit a normaliser on no data")
        flat = (
            data.reshape(-1, data.shape[-2] * 3)
            if data.shape[-1] == 3 and data.ndim >= 3
            else data.reshape(-1, data.shape[-1])
        )
        shift = flat[0].astype(np.float64)
        total = np.zeros(flat.shape[1])
        squares = np.zeros(flat.shape[1])
        for start in range(0, len(flat), CHUNK_ROWS):
            chunk = flat[start : start + CHUNK_ROWS].astype(np.float64) - shift
            total += chunk.sum(axis=0)
            squares += np.square(chunk).sum(axis=0)
        mean = total / len(flat)
        std = np.sqrt(np.maximum(squares / len(flat) - mean**2, 0.0))
        return cls(mean=(mean + shift).astype(np.float32), std=np.maximum(std, MIN_STD).astype(np.float32))

    @property
    def channels(self) -> int:
        return int(self.mean.shape[0])

    def _check(self, data: np.ndarray) -> tuple[np.ndarray, tuple[int, ...]]:
        data = np.asarray(data, dtype=np.float32)
        shape = data.shape
        flat_last = shape[-1] if shape[-1] != 3 or data.ndim < 3 else shape[-2] * 3
        if flat_last != self.channels:
            raise DataError(f"normaliser fitted on {self.channels} channels, got data of shape {shape}")
        return data.reshape(*shape[: data.ndim - (2 if flat_last != shape[-1] else 1)], self.channels), shape

    def transform(self, data: np.ndarray) -> np.ndarray:
        """Normalise (..., T, J, 3) or (..., C); returns the same shape, float32."""
        flat, shape = self._check(data)
        return ((flat - self.mean) / self.std).reshape(shape)

    def inverse(self, data: np.ndarray) -> np.ndarray:
        """Undo :meth:`transform`; same shapes accepted."""
        flat, shape = self._check(data)
        return (flat * self.std + self.mean).reshape(shape)

    def to_dict(self) -> dict:
        return {"mean": self.mean.tolist(), "std": self.std.tolist()}

    @classmethod
    def from_dict(cls, data: dict) -> Normaliser:
        mean, std = np.asarray(data["mean"], np.float32), np.asarray(data["std"], np.float32)
        if mean.shape != std.shape or mean.ndim != 1 or not (np.isfinite(mean).all() and (std > 0).all()):
            raise DataError("normaliser needs equal-length 1-D 'mean' and positive 'std'")
        return cls(mean=mean, std=std)

    def save(self, path: str | Path) -> None:
        write_bytes_atomic(Path(path), json.dumps(self.to_dict()).encode())

    @classmethod
    def load(cls, path: str | Path) -> Normaliser:
        try:
            return cls.from_dict(json.loads(Path(path).read_text()))
        except (OSError, ValueError, KeyError, TypeError) as error:
            raise MotionFormatError(path, f"not a normaliser file ({error})") from None
