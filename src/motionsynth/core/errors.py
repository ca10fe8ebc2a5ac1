"""Typed errors: everything a user can cause raises a subclass of :class:`MotionsynthError`.

The CLI turns these into one line on stderr and a non-zero exit; anything else is a bug
and keeps its traceback.
"""

from __future__ import annotations


class MotionsynthError(Exception):
    """Base class for errors caused by input a user can fix (files, options, labels)."""


class MotionFormatError(MotionsynthError):
    """A motion file cannot be parsed: the message names the file and the line or field."""

    def __init__(self, path: object, message: str, line: int | None = None) -> None:
        where = f"{path}" if line is None else f"{path}, line {line}"
        super().__init__(f"{where}: {message}")
        self.path = path
        self.line = line


class DataError(MotionsynthError):
    """Motion data that parsed but cannot be used as asked (too short, no cycles, empty set)."""


class LabelError(MotionsynthError):
    """A label value or label field that the data or the run does not know."""


class StorageError(MotionsynthError):
    """A file could not be written: the disk is full, the file too large, or the disk read-only."""


class ConfigError(MotionsynthError):
    """A configuration key or value that is unknown or has the wrong type."""


class ShapeError(MotionsynthError, ValueError):
    """A tensor or array of the wrong shape reached a model or a loss; names both shapes."""


class TrainingError(MotionsynthError):
    """Training cannot go on (non-finite loss, data too small for the batch); says why."""


def check_shape(name: str, tensor, expected: tuple) -> None:
    """Raise :class:`ShapeError` unless ``tensor.shape`` matches ``expected`` (None = any)."""
    shape = tuple(tensor.shape)
    if len(shape) != len(expected) or any(e is not None and e != s for e, s in zip(expected, shape)):
        wanted = "(" + ", ".join("*" if e is None else str(e) for e in expected) + ")"
        raise ShapeError(f"{name} must have shape {wanted}, got {shape}")
