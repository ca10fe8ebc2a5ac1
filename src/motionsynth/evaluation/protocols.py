"""The paper's downstream classification protocols (section IV) and their statistics.

Folds of windows: leave-one-subject-out (one fold per subject) and stratified k-fold (subjects
mixed). Each fold names the *generator fold* that may augment it: a generator trained without
any of that fold's test windows (NOTES.md point 7). LOSO generator folds are groups of whole
subjects (K = 5 by default; ``strict``: one generator per test subject); k-fold generator folds
are groups of classifier folds (fold i is served by generator i mod K; ``strict``: one each).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
from scipy import stats
from sklearn.metrics import f1_score

from motionsynth.core.errors import DataError
from motionsynth.data.splits import stratified_kfold, subject_groups


@dataclass(frozen=True)
class Fold:
    protocol: str  # "loso" or "kfold"
    index: int
    name: str  # the test subject, or "fold k"
    train: np.ndarray  # window indices
    test: np.ndarray
    generator: int  # the generator fold that may augment it


def loso(subjects: Sequence[str], generator_folds: int = 5, seed: int = 0, strict: bool = False):
    """LOSO folds and, per generator fold, the windows that generator must not see."""
    subjects = np.asarray(subjects)
    unique = sorted(set(subjects.tolist()))
    k = len(unique) if strict else generator_folds
    held = [test for _, test in subject_groups(subjects, k, seed)]
    group_of = {s: g for g, test in enumerate(held) for s in set(subjects[test].tolist())}
    folds = [
        Fold("loso", i, s, np.flatnonzero(subjects != s), np.flatnonzero(subjects == s), group_of[s])
        for i, s in enumerate(unique)
    ]
    return folds, held


def kfold(labels: Sequence[str], k: int = 10, generator_folds: int = 5, seed: int = 0, strict: bool = False):
    """Stratified k-fold folds and, per generator fold, the windows that generator must not see."""
    splits = stratified_kfold(labels, k, seed)
    g = k if strict else min(generator_folds, k)
    folds = [Fold("kfold", i, f"fold {i + 1}", train, test, i % g) for i, (train, test) in enumerate(splits)]
    held = [np.sort(np.concatenate([f.test for f in folds if f.generator == j])) for j in range(g)]
    return folds, held


def check_leakage(folds: Sequence[Fold], held: Sequence[np.ndarray]) -> None:
    """Raise if any fold's test windows were seen by (not held out from) its generator."""
    for fold in folds:
        seen = np.setdiff1d(fold.test, held[fold.generator])
        if seen.size:
            raise DataError(
                f"{fold.protocol} {fold.name}: its generator fold {fold.generator} saw {seen.size} test windows"
            )


def scarce(train: np.ndarray, labels: np.ndarray, fraction: float, seed: int) -> np.ndarray:
    """A seeded, class-stratified ``fraction`` of the training windows (at least one per class)."""
    if fraction >= 1.0:
        return train
    rng = np.random.default_rng(seed)
    keep = []
    for c in np.unique(labels[train]):
        members = train[labels[train] == c]
        keep.append(rng.choice(members, max(1, int(round(fraction * len(members)))), replace=False))
    return np.sort(np.concatenate(keep))


def f1_per_class(truth: np.ndarray, predicted: np.ndarray, classes: int) -> np.ndarray:
    """(classes,) F1 of each class (0 where a class is neither present nor predicted)."""
    return f1_score(truth, predicted, labels=list(range(classes)), average=None, zero_division=0)


def summarise(per_fold: Sequence[np.ndarray]) -> dict:
    """Mean and standard deviation (ddof 1) over folds, per class, in per cent."""
    a = np.asarray(per_fold, np.float64) * 100
    return {"mean": a.mean(axis=0).tolist(), "std": (a.std(axis=0, ddof=1) if len(a) > 1 else 0 * a[0]).tolist()}


def wilcoxon(baseline: Sequence[float], treated: Sequence[float]) -> dict:
    """Paired Wilcoxon signed-rank test of treated vs baseline (e.g. per-subject F1)."""
    a, b = np.asarray(baseline, np.float64), np.asarray(treated, np.float64)
    difference = b - a
    out = {"n": len(a), "median_difference": float(np.median(difference)), "mean_difference": float(difference.mean())}
    if len(a) < 2 or np.allclose(difference, 0):
        return {**out, "statistic": None, "p": 1.0}
    result = stats.wilcoxon(b, a)
    return {**out, "statistic": float(result.statistic), "p": float(result.pvalue)}
