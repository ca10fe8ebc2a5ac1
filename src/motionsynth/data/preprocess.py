"""Cleaning and canonicalisation: gap filling, removal of global displacement and rotation,
resampling. Each step takes and returns a :class:`Motion` (positions (T, J, 3), metres, Z up).
"""

from __future__ import annotations

from fractions import Fraction
from functools import lru_cache

import numpy as np
from scipy.ndimage import uniform_filter1d
from scipy.signal import firwin, resample_poly

from motionsynth.core.errors import DataError
from motionsynth.core.gaps import fill_gaps, missing_markers
from motionsynth.core.motion import Motion

__all__ = ["canonicalise", "facing", "fill_gaps", "fill_missing", "missing_markers", "resample"]

CANONICAL_MODES = ("frame", "sequence")


def fill_missing(motion: Motion) -> Motion:
    """Fill markers written as (0, 0, 0) by linear interpolation; the mask lands in ``gaps``."""
    gaps = missing_markers(motion.positions)
    if motion.gaps is not None:
        gaps |= motion.gaps
    if not gaps.any():
        return motion
    return motion.with_positions(fill_gaps(motion.positions, gaps, name=motion.source), gaps=gaps)


def facing(motion: Motion, smoothing_s: float = 0.5) -> np.ndarray:
    """(T, 2) unit horizontal forward direction of the body.

    The left-right axis is the sum of the hip and shoulder lines; forward is that axis turned
    90 degrees clockwise seen from above (so with +Y to the left, forward is +X). A centred
    moving average over ``smoothing_s`` seconds keeps the pelvis's own swing within a stride in
    the motion instead of removing it.
    """
    s = motion.skeleton
    p = motion.positions.astype(np.float64)
    across = (p[:, s.index("left_hip")] - p[:, s.index("right_hip")]) + (
        p[:, s.index("left_shoulder")] - p[:, s.index("right_shoulder")]
    )
    forward = np.stack([across[:, 1], -across[:, 0]], axis=-1)
    window = max(1, int(round(smoothing_s * motion.fps)))
    if window > 1:
        forward = uniform_filter1d(forward, size=window, axis=0, mode="nearest")
    norm = np.linalg.norm(forward, axis=-1, keepdims=True)
    if (norm < 1e-9).any():
        raise DataError(
            f"{motion.source or 'motion'}: cannot tell which way the body faces (hips and shoulders coincide)"
        )
    return forward / norm


def canonicalise(motion: Motion, mode: str = "frame", smoothing_s: float = 0.5) -> Motion:
    """Remove global displacement and rotation about the vertical axis.

    ``mode="frame"`` (default) puts the pelvis over the origin and turns the body to face +X in
    every frame: the model sees the motion of the body, never the path through the room (the
    paper's reason for this step). ``mode="sequence"`` applies frame 0's translation and
    rotation to every frame, keeping the path. Height (Z) is never changed.
    """
    if mode not in CANONICAL_MODES:
        raise DataError(f"unknown canonicalisation mode {mode!r}; valid modes: {', '.join(CANONICAL_MODES)}")
    forward = facing(motion, smoothing_s)
    pelvis = motion.positions[:, motion.skeleton.index("pelvis"), :2].astype(np.float64)
    if mode == "sequence":
        forward = np.broadcast_to(forward[:1], forward.shape)
        pelvis = np.broadcast_to(pelvis[:1], pelvis.shape)
    cos, sin = forward[:, 0], forward[:, 1]  # rotate by -heading: forward -> +X
    xy = motion.positions[..., :2] - pelvis[:, None, :]
    x = cos[:, None] * xy[..., 0] + sin[:, None] * xy[..., 1]
    y = -sin[:, None] * xy[..., 0] + cos[:, None] * xy[..., 1]
    positions = np.stack([x, y, motion.positions[..., 2]], axis=-1)
    metadata = dict(motion.metadata, canonical=mode)
    return motion.with_positions(positions, metadata=metadata)


@lru_cache(maxsize=64)
def _low_pass(up: int, down: int) -> np.ndarray:
    """resample_poly's own anti-aliasing filter for a reduced ``up``/``down`` (a Kaiser-windowed
    sinc, beta 5, 10 taps per rate on each side), designed once per ratio rather than per clip
    (a library of one rate spent a quarter of its resampling time designing it again)."""
    rate = max(up, down)
    taps = firwin(2 * 10 * rate + 1, 1.0 / rate, window=("kaiser", 5.0))
    taps.flags.writeable = False  # shared by every call (resample_poly copies it before scaling)
    return taps


def resample(motion: Motion, fps: float = 30.0) -> Motion:
    """Resample to ``fps`` with a polyphase anti-aliasing filter (scipy.signal.resample_poly)."""
    if not (np.isfinite(fps) and fps > 0):
        raise DataError(f"target fps must be positive, got {fps}")
    if abs(fps - motion.fps) < 1e-9:
        return motion
    ratio = Fraction(fps / motion.fps).limit_denominator(1000)
    if motion.num_frames < 2:
        raise DataError(f"{motion.source or 'motion'}: cannot resample a single frame")
    up, down = ratio.numerator, ratio.denominator
    positions = resample_poly(
        motion.positions.astype(np.float64), up, down, axis=0, padtype="line", window=_low_pass(up, down)
    )
    return motion.with_positions(positions, fps=motion.fps * up / down)
