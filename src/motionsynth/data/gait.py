"""Gait measurements on any bml15 walking motion (real or synthetic), for calibration.

Every measure is a median over the gait cycles that :func:`~motionsynth.data.segment.heel_strikes`
finds, so starts, stops and turns weigh little.
"""

from __future__ import annotations

import numpy as np

from motionsynth.core.errors import DataError
from motionsynth.core.motion import Motion
from motionsynth.data.preprocess import canonicalise
from motionsynth.data.segment import heel_strikes

BONE_NAMES = {
    ("neck", "head"): "neck-head",
    ("neck", "left_shoulder"): "neck-shoulder",
    ("left_shoulder", "left_elbow"): "upper arm",
    ("left_elbow", "left_wrist"): "forearm",
    ("neck", "pelvis"): "neck-pelvis",
    ("pelvis", "left_hip"): "pelvis-hip",
    ("left_hip", "left_knee"): "thigh",
    ("left_knee", "left_ankle"): "shank",
}
MEASURES = (
    "stride frequency (Hz)",
    "walking speed (m/s)",
    "knee flexion range (deg)",
    "pelvis vertical excursion (m)",
    "arm swing amplitude (m)",
    "arm-leg phase (deg)",
)


def bone_lengths(motion: Motion) -> dict[str, float]:
    """Mean length (metres) of the named bones, left and right averaged."""
    s, p = motion.skeleton, motion.positions.astype(np.float64)
    out = {}
    for (a, b), name in BONE_NAMES.items():
        lengths = [np.linalg.norm(p[:, s.index(a)] - p[:, s.index(b)], axis=-1).mean()]
        if "left" in a or "left" in b:
            lengths.append(
                np.linalg.norm(
                    p[:, s.index(a.replace("left", "right"))] - p[:, s.index(b.replace("left", "right"))], axis=-1
                ).mean()
            )
        out[name] = float(np.mean(lengths))
    return out


def knee_flexion(motion: Motion, side: str = "left") -> np.ndarray:
    """(T,) knee flexion in degrees: the angle between the thigh and shank directions."""
    s, p = motion.skeleton, motion.positions.astype(np.float64)
    thigh = p[:, s.index(f"{side}_knee")] - p[:, s.index(f"{side}_hip")]
    shank = p[:, s.index(f"{side}_ankle")] - p[:, s.index(f"{side}_knee")]
    cos = np.sum(thigh * shank, -1) / (np.linalg.norm(thigh, axis=-1) * np.linalg.norm(shank, axis=-1))
    return np.degrees(np.arccos(np.clip(cos, -1.0, 1.0)))


def _per_cycle(signal: np.ndarray, strikes: np.ndarray) -> float:
    """Median over cycles of the signal's range (max - min)."""
    return float(np.median([np.ptp(signal[a:b]) for a, b in zip(strikes[:-1], strikes[1:])]))


def _phase_at(signal: np.ndarray, frequency: float, fps: float) -> complex:
    t = np.arange(len(signal)) / fps
    return complex(np.sum((signal - signal.mean()) * np.exp(-2j * np.pi * frequency * t)))


def measure_gait(motion: Motion) -> dict[str, float]:
    """The calibration measures of one walking motion (see :data:`MEASURES` and docs/synthetic.md)."""
    strikes = heel_strikes(motion, "left")
    if len(strikes) < 3:
        raise DataError(f"{motion.source or 'motion'}: fewer than 3 heel strikes; is this walking?")
    durations = np.diff(strikes) / motion.fps
    frequency = 1.0 / float(np.median(durations))
    s = motion.skeleton
    p = motion.positions.astype(np.float64)
    span = slice(strikes[0], strikes[-1])
    pelvis = p[:, s.index("pelvis")]
    speed = np.linalg.norm(np.diff(pelvis[span, :2], axis=0), axis=-1) * motion.fps
    body = canonicalise(motion, mode="frame").positions.astype(np.float64)
    wrist = body[:, s.index("left_wrist"), 0]
    ankle = body[:, s.index("left_ankle"), 0]
    phase = np.angle(
        _phase_at(wrist[span], frequency, motion.fps) / _phase_at(ankle[span], frequency, motion.fps), deg=True
    )
    return {
        "stride frequency (Hz)": frequency,
        "walking speed (m/s)": float(np.median(speed)),
        "knee flexion range (deg)": _per_cycle(knee_flexion(motion), strikes),
        "pelvis vertical excursion (m)": _per_cycle(pelvis[:, 2], strikes),
        "arm swing amplitude (m)": _per_cycle(wrist, strikes),
        "arm-leg phase (deg)": float(abs(phase)),
    }
