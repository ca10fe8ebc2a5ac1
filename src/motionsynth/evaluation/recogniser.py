"""The recognition evaluator: one CNN per data set and label, trained once on real data.

FID, diversity, multimodality and the classification accuracy score all read features or
predictions of a recognition network. Retraining it on every call makes those numbers
incomparable between calls, so :func:`evaluator_for` trains it once on the real training
split, states its accuracy on the held-out split, and caches it under a hash of the data,
the label and the classifier settings (``$MOTIONSYNTH_CACHE/recogniser-<hash>.pt``).
"""

from __future__ import annotations

import io
from dataclasses import asdict, dataclass
from pathlib import Path

import numpy as np
import torch

from motionsynth.core.atomic import write_bytes_atomic
from motionsynth.core.errors import DataError
from motionsynth.evaluation.classify import ClassifierConfig, Pool, fit_one
from motionsynth.evaluation.standard import digest, features_of
from motionsynth.models import MotionCNN


def flat(positions: np.ndarray) -> np.ndarray:
    """(N, T, J, 3) -> (N, T, 3J) float32."""
    return np.ascontiguousarray(positions.reshape(*positions.shape[:2], -1), dtype=np.float32)


@dataclass
class Evaluator:
    """A recognition CNN with its input standardisation, classes and held-out accuracy."""

    model: MotionCNN
    mean: torch.Tensor
    std: torch.Tensor
    classes: tuple[str, ...]
    accuracy: float  # on the held-out real clips
    recall: dict[str, float]  # per class, on the held-out real clips
    key: str

    def features(self, clips: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Penultimate features (N, D) and predicted class indices (N,) of clips (N, T, C)."""
        return features_of(self.model, self.mean, self.std, clips)

    def labels(self, values) -> np.ndarray:
        """Class indices of label values; an unknown value is a :class:`DataError`."""
        index = {c: i for i, c in enumerate(self.classes)}
        try:
            return np.array([index[str(v)] for v in values], dtype=np.int64)
        except KeyError as error:
            raise DataError(f"label {error.args[0]!r} is not among the evaluator's classes {self.classes}") from None


def recall_per_class(predicted: np.ndarray, truth: np.ndarray, classes) -> dict[str, float]:
    return {
        c: float(np.mean(predicted[truth == i] == i)) if (truth == i).any() else float("nan")
        for i, c in enumerate(classes)
    }


def evaluator_for(
    clips_train: np.ndarray, labels_train, clips_test: np.ndarray, labels_test, config: ClassifierConfig, cache: Path
) -> Evaluator:
    """The evaluator for these real clips (N, T, C): trained on the training clips once, cached."""
    classes = tuple(sorted(set(map(str, labels_train))))
    if len(classes) < 2:
        raise DataError(f"a recognition evaluator needs at least 2 classes, got {classes}")
    if len(clips_test) == 0:
        raise DataError("a recognition evaluator needs held-out real clips to state its accuracy")
    y_train = np.array([classes.index(str(v)) for v in labels_train])
    y_test = np.array([classes.index(str(v)) for v in labels_test])
    key = digest(clips_train, y_train, clips_test, y_test, repr(classes), asdict(config))
    path = cache / f"recogniser-{key}.pt"
    model = MotionCNN(clips_train.shape[2], len(classes), config.hidden, config.features)
    if path.is_file():
        try:
            state = torch.load(path, map_location="cpu", weights_only=True)
            model.load_state_dict(state["model"])
            model.eval()
            return Evaluator(model, state["mean"], state["std"], classes, float(state["accuracy"]),
                             {c: float(state["recall"][i]) for i, c in enumerate(classes)}, key)  # fmt: skip
        except (OSError, RuntimeError, KeyError, ValueError):
            pass  # unreadable or stale: train again and overwrite
    pool = Pool(clips_train, y_train, classes)
    model, mean, std = fit_one(pool, np.arange(len(y_train)), config, seed=0)
    evaluator = Evaluator(model, mean, std, classes, 0.0, {}, key)
    _, predicted = evaluator.features(clips_test)
    evaluator.accuracy = float(np.mean(predicted == y_test))
    evaluator.recall = recall_per_class(predicted, y_test, classes)
    buffer = io.BytesIO()
    recall = torch.tensor([evaluator.recall[c] for c in classes])
    torch.save(
        {"model": model.state_dict(), "mean": mean, "std": std, "accuracy": evaluator.accuracy, "recall": recall},
        buffer,
    )
    cache.mkdir(parents=True, exist_ok=True)
    write_bytes_atomic(path, buffer.getvalue())
    return evaluator


def evaluator_of(data, train: np.ndarray, test: np.ndarray, label: str, prior: int, config: ClassifierConfig,
                 cache: Path) -> Evaluator:  # fmt: skip
    """The evaluator of a prepared data set's real windows' continuations (frames ``prior``
    on, labelled by ``label``): trained once on windows ``train``, its accuracy stated on
    ``test``, cached by data hash (:func:`evaluator_for`)."""
    clips = flat(data.windows[:, prior:])
    labels = data.labels[label]
    return evaluator_for(clips[train], labels[train], clips[test], labels[test], config, cache)
