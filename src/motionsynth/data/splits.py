"""Subject-aware splits. Each returns a list of (train indices, test indices) pairs."""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
from sklearn.model_selection import LeaveOneGroupOut, StratifiedGroupKFold, StratifiedKFold

from motionsynth.core.errors import DataError

Folds = list[tuple[np.ndarray, np.ndarray]]


def leave_one_subject_out(subjects: Sequence[str]) -> Folds:
    """One fold per subject; fold i tests on the i-th subject in sorted order."""
    subjects = np.asarray(subjects)
    if len(set(subjects.tolist())) < 2:
        raise DataError("leave-one-subject-out needs at least 2 subjects")
    order = {s: i for i, s in enumerate(sorted(set(subjects.tolist())))}
    groups = np.array([order[s] for s in subjects])
    return [(train, test) for train, test in LeaveOneGroupOut().split(subjects, groups=groups)]


def stratified_kfold(labels: Sequence[str], k: int = 10, seed: int = 0) -> Folds:
    """Stratified k-fold over examples (subjects mixed across folds, as the paper's 10-fold)."""
    labels = np.asarray(labels)
    smallest = min(np.unique(labels, return_counts=True)[1])
    if smallest < k:
        raise DataError(
            f"stratified {k}-fold needs at least {k} examples of each class; the smallest class has {smallest}"
        )
    folds = StratifiedKFold(n_splits=k, shuffle=True, random_state=seed)
    return list(folds.split(np.zeros(len(labels)), labels))


def stratified_group_kfold(labels: Sequence[str], groups: Sequence[str], k: int = 10, seed: int = 0) -> Folds:
    """Stratified k-fold of whole groups (e.g. recordings): no group on both sides of a fold,
    class proportions as even as the groups allow (scikit-learn's StratifiedGroupKFold)."""
    labels, groups = np.asarray(labels), np.asarray(groups)
    per_class = {str(c): len(set(groups[labels == c].tolist())) for c in np.unique(labels)}
    smallest = min(per_class, key=per_class.get)
    if per_class[smallest] < k:
        raise DataError(
            f"stratified {k}-fold by recording needs at least {k} recordings of each class; "
            f"{smallest!r} has {per_class[smallest]}"
        )
    folds = StratifiedGroupKFold(n_splits=k, shuffle=True, random_state=seed)
    return list(folds.split(np.zeros(len(labels)), labels, groups))


def subject_groups(subjects: Sequence[str], k: int = 5, seed: int = 0) -> Folds:
    """k folds of whole subjects: no subject is in both the train and test side of a fold."""
    subjects = np.asarray(subjects)
    unique = sorted(set(subjects.tolist()))
    if len(unique) < k:
        raise DataError(f"{k} subject groups need at least {k} subjects, got {len(unique)}")
    shuffled = np.random.default_rng(seed).permutation(unique)
    folds = []
    for group in np.array_split(shuffled, k):
        test = np.flatnonzero(np.isin(subjects, group))
        folds.append((np.setdiff1d(np.arange(len(subjects)), test), test))
    return folds


def holdout_subjects(subjects: Sequence[str], fraction: float = 0.2, seed: int = 0) -> list[str]:
    """A seeded random subset of whole subjects (at least one) to hold out for testing."""
    unique = sorted(set(subjects))
    if not 0 < fraction < 1:
        raise DataError(f"test fraction must be between 0 and 1, got {fraction}")
    if len(unique) < 2:
        raise DataError("holding out test subjects needs at least 2 subjects")
    count = min(len(unique) - 1, max(1, int(round(fraction * len(unique)))))
    return sorted(np.random.default_rng(seed).choice(unique, size=count, replace=False).tolist())
