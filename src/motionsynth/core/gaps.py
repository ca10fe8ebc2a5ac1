"""Missing-marker handling shared by the readers and the preprocessing steps."""

from __future__ import annotations

import numpy as np

from motionsynth.core.errors import DataError


def missing_markers(positions: np.ndarray) -> np.ndarray:
    """(T, J) bool: markers written as exactly (0, 0, 0), the library's code for 'missing'."""
    return np.all(positions == 0.0, axis=-1)


def fill_gaps(positions: np.ndarray, gaps: np.ndarray, *, name: str = "motion") -> np.ndarray:
    """Fill masked markers by linear interpolation over time, per joint and axis.

    Args:
        positions: (T, J, 3) positions; values under the mask are ignored.
        gaps: (T, J) bool, True where a marker is missing.
    Returns:
        (T, J, 3) float32 copy; gaps before the first or after the last valid frame take the
        nearest valid value. A joint missing in every frame is a :class:`DataError`.
    """
    positions = np.asarray(positions, dtype=np.float32)
    gaps = np.asarray(gaps, dtype=bool)
    if gaps.shape != positions.shape[:2]:
        raise DataError(f"{name}: gap mask shape {gaps.shape} does not match {positions.shape[:2]}")
    filled = positions.copy()
    if not gaps.any():
        return filled
    frames = np.arange(positions.shape[0])
    for joint in np.flatnonzero(gaps.any(axis=0)):
        valid = ~gaps[:, joint]
        if not valid.any():
            raise DataError(f"{name}: joint {joint} is missing in every frame")
        for axis in range(3):
            filled[~valid, joint, axis] = np.interp(frames[~valid], frames[valid], positions[valid, joint, axis])
    return filled
