"""Motion metrics on positions (N, T, J, 3) in metres."""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from motionsynth.core.skeleton import CONTACT_HEIGHT, angle_triplets, bone_lengths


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
    ankles = s.ankles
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


# --- Metrics of the evaluation (issue 6). Positions are (N, T, J, 3) in metres, Z up. ---


def joint_angles(positions: np.ndarray, skeleton) -> np.ndarray:
    """(..., J, 3) -> (..., A) angles in degrees at the joints of :func:`angle_triplets`; scale-
    and rotation-invariant (the paper's angle-space representation)."""
    triplets = np.array(angle_triplets(skeleton))
    p = np.asarray(positions, dtype=np.float64)
    u = p[..., triplets[:, 0], :] - p[..., triplets[:, 1], :]
    v = p[..., triplets[:, 2], :] - p[..., triplets[:, 1], :]
    cos = (u * v).sum(-1) / np.maximum(np.linalg.norm(u, axis=-1) * np.linalg.norm(v, axis=-1), 1e-12)
    return np.degrees(np.arccos(np.clip(cos, -1.0, 1.0)))


def mean_angle_curve(positions: np.ndarray, skeleton) -> np.ndarray:
    """(N, T, J, 3) -> (T,): the mean joint angle per frame over joints and motions (Fig. 6)."""
    return joint_angles(positions, skeleton).mean(axis=(0, 2))


def angle_error_curve(generated: np.ndarray, truth: np.ndarray, skeleton) -> np.ndarray:
    """(T,) mean over motions and joints of |angle(generated) - angle(truth)| per frame (degrees)."""
    return np.abs(joint_angles(generated, skeleton) - joint_angles(truth, skeleton)).mean(axis=(0, 2))


def position_error_curve(generated: np.ndarray, truth: np.ndarray) -> np.ndarray:
    """(T,) mean joint distance (metres) to the ground-truth continuation at each frame."""
    return np.linalg.norm(np.asarray(generated, np.float64) - truth, axis=-1).mean(axis=(0, 2))


def motion_energy(positions: np.ndarray, fps: float) -> np.ndarray:
    """(T-1,) mean joint speed (m/s) per frame over motions and joints: a collapse to a still
    (mean) pose shows as energy falling towards zero."""
    return np.linalg.norm(np.diff(np.asarray(positions, np.float64), axis=1), axis=-1).mean(axis=(0, 2)) * fps


def jitter(positions: np.ndarray, fps: float) -> dict:
    """Mean joint acceleration (m/s^2) and jerk (m/s^3) magnitudes, by finite differences."""
    p = np.asarray(positions, np.float64)
    acceleration = np.diff(p, n=2, axis=1) * fps**2
    jerk = np.diff(p, n=3, axis=1) * fps**3
    return {
        "acceleration_m_per_s2": float(np.linalg.norm(acceleration, axis=-1).mean())
        if acceleration.size
        else float("nan"),
        "jerk_m_per_s3": float(np.linalg.norm(jerk, axis=-1).mean()) if jerk.size else float("nan"),
    }  # fewer than 3 (4) frames: undefined


def foot_skating(positions: np.ndarray, fps: float, skeleton, contact_height: float = CONTACT_HEIGHT) -> float:
    """Mean horizontal ankle speed (m/s) over the frames where that ankle is in ground contact:
    within ``contact_height`` of the motion's lowest ankle height. Zero for planted feet.
    (In the canonical body frame the pelvis stays over the origin, so a real stance foot moves
    back at walking speed: compare generated with real values, not with zero.)"""
    p = np.asarray(positions, np.float64)
    ankles = skeleton.ankles
    if not ankles:
        return float("nan")
    feet = p[:, :, ankles]  # (N, T, 2, 3)
    ground = feet[..., 2].min(axis=(1, 2), keepdims=True)  # (N, 1, 1)
    contact = (feet[:, 1:, :, 2] - ground) < contact_height  # (N, T-1, 2), at the later frame
    speed = np.linalg.norm(np.diff(feet[..., :2], axis=1), axis=-1) * fps
    return float(speed[contact].mean()) if contact.any() else 0.0


def bone_error_vs_seed(generated: np.ndarray, seed: np.ndarray, skeleton) -> float:
    """:func:`bone_length_error` of generated frames against each motion's mean seed bones."""
    reference = bone_lengths(np.asarray(seed, np.float64), skeleton.bones).mean(axis=1)
    return bone_length_error(np.asarray(generated, np.float64), reference, skeleton.bones)


# The registry: every metric of a generated continuation against its seed and ground truth.
# Each takes (generated, truth, seed, skeleton, fps) with generated/truth (N, T, J, 3), seed
# (N, P, J, 3), and returns a number or a curve over the frames.
REGISTRY = {
    "mean_angle_curve_deg": lambda g, t, s, sk, fps: mean_angle_curve(g, sk),
    "angle_error_curve_deg": lambda g, t, s, sk, fps: angle_error_curve(g, t, sk),
    "position_error_curve_m": lambda g, t, s, sk, fps: position_error_curve(g, t),
    "energy_curve_m_per_s": lambda g, t, s, sk, fps: motion_energy(g, fps),
    "bone_length_error": lambda g, t, s, sk, fps: bone_error_vs_seed(g, s, sk),
    "foot_skating_m_per_s": lambda g, t, s, sk, fps: foot_skating(g, fps, sk),
    "jitter": lambda g, t, s, sk, fps: jitter(g, fps),
    "seam_jump_m": lambda g, t, s, sk, fps: float(
        seam_jump(np.asarray(s, np.float64), np.asarray(g, np.float64)).mean()
    ),
}


def motion_metrics(generated: np.ndarray, truth: np.ndarray, seed: np.ndarray, skeleton, fps: float) -> dict:
    """Every registered metric; curves as lists."""
    out = {}
    for name, metric in REGISTRY.items():
        value = metric(generated, truth, seed, skeleton, fps)
        out[name] = value.tolist() if isinstance(value, np.ndarray) else value
    return out
