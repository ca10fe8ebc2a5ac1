"""Motion metrics on positions (N, T, J, 3) in metres."""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from motionsynth.core.skeleton import bone_lengths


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


def rigid_bone_deviation(motion) -> float:
    """Largest change (metres) of any bone's length from its mean over the motion: how far a
    rigid skeleton (e.g. a rotations-only BVH) puts a joint from the motion at most, per bone."""
    lengths = bone_lengths(motion.positions.astype(np.float64), motion.skeleton.bones)
    return float(np.abs(lengths - lengths.mean(axis=0)).max())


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


def per_second_diagnostics(motion, reference_lengths: np.ndarray | None = None) -> list[dict]:
    """For each whole second of a motion: bone-length error against ``reference_lengths``
    (default: the first second's mean), motion energy (mean joint speed, m/s) and the lowest
    ankle height (m). Drift, explosion or collapse to a still pose show up here over time."""
    s = motion.skeleton
    p = motion.positions.astype(np.float64)
    fps = motion.fps
    step = max(1, int(fps))  # frames per (whole) second
    lengths = bone_lengths(p, s.bones)
    reference = lengths[:step].mean(axis=0) if reference_lengths is None else reference_lengths
    speed = np.linalg.norm(np.diff(p, axis=0), axis=-1).mean(axis=-1) * fps
    ankles = [s.index(n) for n in ("left_ankle", "right_ankle") if n in s.joint_names]
    rows = []
    for second, start in enumerate(range(0, len(p) - step + 1, step)):
        window = slice(start, start + step)
        rows.append({
            "second": second,
            "bone_length_error": float(np.mean(np.abs(lengths[window] - reference) / reference)),
            "motion_energy_m_per_s": float(speed[start : start + step - 1].mean()) if step > 1 else 0.0,
            "lowest_ankle_m": float(p[window][:, ankles, 2].min()) if ankles else float("nan"),
            "finite": bool(np.isfinite(p[window]).all()),
        })  # fmt: skip
    return rows
