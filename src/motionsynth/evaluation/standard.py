"""The Frechet distance (FID) on a recognition network's features, the features themselves,
and the hash that caches what depends on them. The statistics built on them (FID against its
real-vs-real floor, diversity, multimodality) are in :mod:`motionsynth.evaluation.quality`.
"""

from __future__ import annotations

import hashlib
import warnings

import numpy as np
import torch
from scipy import linalg

from motionsynth.core.errors import DataError


def fid(a: np.ndarray, b: np.ndarray) -> float:
    """Frechet distance between Gaussians fitted to feature sets a (N, D) and b (M, D)."""
    if len(a) < 2 or len(b) < 2:
        raise DataError(f"FID needs at least 2 feature vectors per set, got {len(a)} and {len(b)}")
    return frechet(*gaussian(a), *gaussian(b))


def gaussian(features: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    f = np.asarray(features, np.float64)
    return f.mean(axis=0), np.cov(f, rowvar=False)


def frechet(mu1: np.ndarray, s1: np.ndarray, mu2: np.ndarray, s2: np.ndarray) -> float:
    """Frechet distance of two Gaussians. Only a singular covariance (e.g. a feature that is
    always zero) is regularised (1e-6 on the diagonal, as pytorch-fid does); a well-conditioned
    pair is computed as it is, whatever warnings the square root gives."""
    if _singular(s1) or _singular(s2):
        eye = np.eye(len(s1)) * 1e-6
        s1, s2 = s1 + eye, s2 + eye
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        root = linalg.sqrtm(s1 @ s2)
    root = np.real(root)
    return float(max(((mu1 - mu2) ** 2).sum() + np.trace(s1) + np.trace(s2) - 2.0 * np.trace(root), 0.0))


def _singular(covariance: np.ndarray) -> bool:
    values = np.linalg.eigvalsh(covariance)
    return bool(values[0] <= 1e-10 * max(values[-1], 1e-300))


def features_of(model, mean: torch.Tensor, std: torch.Tensor, clips: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Penultimate features (N, D) and predicted classes (N,) of clips (N, T, C)."""
    feats, preds = [], []
    with torch.no_grad():
        for i in range(0, len(clips), 1024):
            x = (torch.as_tensor(np.asarray(clips[i : i + 1024], np.float32)) - mean) / std
            f = model.features(x)
            feats.append(f.numpy())
            preds.append(model.head(f).argmax(-1).numpy())
    return np.concatenate(feats), np.concatenate(preds)


def digest(*parts) -> str:
    """A short hash of arrays, tensors, state dicts and plain values."""
    h = hashlib.sha256()
    for part in parts:
        if isinstance(part, dict):
            for key in sorted(part):
                h.update(str(key).encode())
                h.update(digest(part[key]).encode())
        elif isinstance(part, torch.Tensor):
            h.update(part.detach().cpu().numpy().tobytes())
        elif isinstance(part, np.ndarray):
            h.update(str(part.dtype).encode() + str(part.shape).encode())
            h.update(np.ascontiguousarray(part).tobytes())
        else:
            h.update(repr(part).encode())
    return h.hexdigest()[:20]
