"""Motion metrics on positions (N, T, J, 3) in metres."""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np


def bone_lengths(positions: np.ndarray, bones: Sequence[tuple[int, int]]) -> np.ndarray:
    """(..., J, 3) -> (..., S) bone lengths."""
    parents, children = [a for a, _ in bones], [b for _, b in bones]
    return np.linalg.norm(positions[..., children, :] - positions[..., parents, :], axis=-1)


def bone_length_error(generated: np.ndarray, reference: np.ndarray, bones: Sequence[tuple[int, int]]) -> float:
    """Mean |len - len_ref| / len_ref over samples, frames and bones.

    Args:
        generated: (N, T, J, 3).
        reference: (N, S) reference bone lengths, e.g. each subject's mean over a real window
            (a single noisy frame would add its own marker noise, about 1.4 % on the
            synthetic library, to the error).
    """
    lengths = bone_lengths(generated, bones)
    ref = np.asarray(reference)[:, None, :]
    return float(np.mean(np.abs(lengths - ref) / ref))


def frame_steps(positions: np.ndarray) -> np.ndarray:
    """(N, T, J, 3) -> (N, T-1): mean joint displacement between consecutive frames (metres)."""
    return np.linalg.norm(np.diff(positions, axis=1), axis=-1).mean(axis=-1)


def seam_jump(seed: np.ndarray, generated: np.ndarray) -> np.ndarray:
    """(N,) mean joint distance between the last seed frame and the first generated frame."""
    return np.linalg.norm(generated[:, 0] - seed[:, -1], axis=-1).mean(axis=-1)


def temporal_spread(positions: np.ndarray) -> float:
    """Mean over samples and joints of the positions' standard deviation over time (metres):
    near zero for a frozen pose."""
    return float(np.linalg.norm(positions.std(axis=1), axis=-1).mean())
