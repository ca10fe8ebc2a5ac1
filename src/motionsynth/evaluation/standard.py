"""The field's metrics (Action2Motion, ACTOR, MDM) on a recognition network's features.

FID between generated and real feature sets, recognition accuracy of generated motions,
diversity (mean distance of random pairs) and multimodality (mean distance of same-class
pairs), each repeated with different seeds and reported as mean and 1.96 * std / sqrt(n).
The recognition network is a :class:`~motionsynth.models.MotionCNN` trained on real motions;
its real-data feature statistics are cached on disk under a hash of everything they depend on.
"""

from __future__ import annotations

import hashlib
import warnings
from pathlib import Path

import numpy as np
import torch
from scipy import linalg

from motionsynth.core.atomic import write_arrays_atomic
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
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        root = linalg.sqrtm(s1 @ s2)
    if caught or not np.isfinite(root).all():
        # a singular product (e.g. a feature that is always zero): regularise both, as pytorch-fid does
        eye = np.eye(len(s1)) * 1e-6
        root = linalg.sqrtm((s1 + eye) @ (s2 + eye))
    root = np.real(root)
    return float(max(((mu1 - mu2) ** 2).sum() + np.trace(s1) + np.trace(s2) - 2.0 * np.trace(root), 0.0))


def diversity(features: np.ndarray, pairs: int, rng: np.random.Generator) -> float:
    """Mean distance between ``pairs`` random pairs of feature vectors."""
    f = np.asarray(features, np.float64)
    a, b = rng.integers(0, len(f), pairs), rng.integers(0, len(f), pairs)
    return float(np.linalg.norm(f[a] - f[b], axis=-1).mean())


def multimodality(features: np.ndarray, labels: np.ndarray, pairs: int, rng: np.random.Generator) -> float:
    """Mean distance of ``pairs`` random same-class pairs per class, averaged over classes."""
    f, labels = np.asarray(features, np.float64), np.asarray(labels)
    means = []
    for c in np.unique(labels):
        members = np.flatnonzero(labels == c)
        a, b = rng.choice(members, pairs), rng.choice(members, pairs)
        means.append(np.linalg.norm(f[a] - f[b], axis=-1).mean())
    return float(np.mean(means))


def interval(values) -> dict:
    """Mean and 1.96 * std / sqrt(n) of repeated measurements."""
    v = np.asarray(values, np.float64)
    return {"mean": float(v.mean()), "ci95": float(1.96 * v.std() / np.sqrt(len(v))), "n": len(v)}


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


def cached_features(cache: Path, key: str, compute) -> dict:
    """``compute()`` -> dict of arrays, kept in ``cache/features-<key>.npz`` and reused."""
    path = cache / f"features-{key}.npz"
    if path.is_file():
        try:
            with np.load(path, allow_pickle=False) as archive:
                return {k: archive[k] for k in archive.files}
        except (OSError, ValueError):
            pass  # unreadable: compute again and overwrite
    values = compute()
    cache.mkdir(parents=True, exist_ok=True)
    write_arrays_atomic(path, **values)
    return values


def standard_metrics(
    recogniser, mean, std, real: np.ndarray, real_labels: np.ndarray, generate, repetitions: int, cache: Path,
    seed: int = 0, diversity_pairs: int = 200, multimodality_pairs: int = 20,
) -> dict:  # fmt: skip
    """FID, accuracy, diversity and multimodality of ``generate(rep) -> (clips, labels)``
    against real clips, over ``repetitions`` seeds, with the real-vs-real floor (FID of two
    disjoint random halves of the real clips) and real data's own values."""
    key = digest(recogniser.state_dict(), mean, std, real, real_labels)
    stats = cached_features(
        cache, key, lambda: dict(zip(("features", "predicted"), features_of(recogniser, mean, std, real), strict=True))
    )
    real_features, real_predicted = stats["features"], stats["predicted"]
    generated: dict[str, list] = {"fid": [], "accuracy": [], "diversity": [], "multimodality": []}
    real_values: dict[str, list] = {"fid_real_vs_real": [], "diversity": [], "multimodality": []}
    for rep in range(repetitions):
        rng = np.random.default_rng(seed + rep)
        clips, labels = generate(rep)
        features, predicted = features_of(recogniser, mean, std, clips)
        generated["fid"].append(fid(features, real_features))
        generated["accuracy"].append(float(np.mean(predicted == labels)))
        generated["diversity"].append(diversity(features, diversity_pairs, rng))
        generated["multimodality"].append(multimodality(features, labels, multimodality_pairs, rng))
        halves = rng.permutation(len(real_features))
        first, second = halves[: len(halves) // 2], halves[len(halves) // 2 :]
        real_values["fid_real_vs_real"].append(fid(real_features[first], real_features[second]))
        real_values["diversity"].append(diversity(real_features, diversity_pairs, rng))
        real_values["multimodality"].append(multimodality(real_features, real_labels, multimodality_pairs, rng))
    return {
        "generated": {k: interval(v) for k, v in generated.items()},
        "real": {
            **{k: interval(v) for k, v in real_values.items()},
            "accuracy": float(np.mean(real_predicted == real_labels)),
        },
        "repetitions": repetitions,
        "real_clips": len(real),
    }
