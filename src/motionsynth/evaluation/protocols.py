"""The paper's downstream classification protocols (section IV) and their statistics.

Folds of windows: leave-one-subject-out (one fold per subject) and stratified k-fold (subjects
mixed, whole recordings: windows overlap by 80 %, so two windows of one recording must not sit
on both sides of a fold). Each fold names the *generator fold* that may augment it: a generator
trained without any recording of that fold's test windows. LOSO generator folds are groups of
whole subjects (K = 5 by default; ``strict``: one generator per test subject); k-fold generator
folds are groups of classifier folds (fold i is served by generator i mod K; ``strict``: one each).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
from scipy import stats
from sklearn.metrics import f1_score

from motionsynth.core.errors import DataError
from motionsynth.data.splits import stratified_group_kfold, subject_groups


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


def kfold(
    labels: Sequence[str],
    recordings: Sequence[str],
    k: int = 10,
    generator_folds: int = 5,
    seed: int = 0,
    strict: bool = False,
):
    """Stratified k-fold folds of whole recordings and, per generator fold, the windows that
    generator must not see."""
    splits = stratified_group_kfold(labels, recordings, k, seed)
    g = k if strict else min(generator_folds, k)
    folds = [Fold("kfold", i, f"fold {i + 1}", train, test, i % g) for i, (train, test) in enumerate(splits)]
    held = [np.sort(np.concatenate([f.test for f in folds if f.generator == j])) for j in range(g)]
    return folds, held


def shared_recordings(recordings: np.ndarray, a: np.ndarray, b: np.ndarray) -> list[str]:
    """The recordings that windows ``a`` and windows ``b`` (indices) both come from."""
    return sorted(set(recordings[a].tolist()) & set(recordings[b].tolist()))


def check_leakage(folds: Sequence[Fold], held: Sequence[np.ndarray], recordings: np.ndarray) -> None:
    """Raise if any fold's classifier or generator trained on a recording it is tested on."""
    recordings = np.asarray(recordings)
    everything = np.arange(len(recordings))
    for fold in folds:
        shared = shared_recordings(recordings, fold.train, fold.test)
        if shared:
            raise DataError(f"{fold.protocol} {fold.name}: train and test share {len(shared)} recordings")
        seen = shared_recordings(recordings, np.setdiff1d(everything, held[fold.generator]), fold.test)
        if seen:
            raise DataError(
                f"{fold.protocol} {fold.name}: its generator fold {fold.generator} trained on {len(seen)} "
                f"of its test recordings ({seen[0]}, ...)"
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


def scarce_fold(
    fold: Fold, held: np.ndarray, generator_train: np.ndarray | None, labels: np.ndarray, fraction: float
) -> np.ndarray:
    """A LOSO fold's real training windows under scarcity.

    ``generator_train`` (the windows the fold's scarcity generator trained on, drawn from the
    subjects outside its generator fold ``held``) is part of it, so real + synthetic never
    carries real information the classifier was denied; the rest is the same ``fraction`` of
    the fold's training windows inside ``held``. None: the first version's protocol, a
    ``fraction`` of the whole fold, augmented by a generator trained on all of it."""
    seed = 1000 * fold.index + round(fraction * 100)
    if generator_train is None:
        return scarce(fold.train, labels, fraction, seed)
    inside = np.intersect1d(fold.train, held)
    extra = scarce(inside, labels, fraction, seed) if inside.size else inside
    return np.union1d(generator_train, extra)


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
