"""Cutting motions into training examples: gait cycles by heel strike, fixed windows."""

from __future__ import annotations

import numpy as np
from scipy.interpolate import CubicSpline
from scipy.signal import find_peaks

from motionsynth.core.errors import DataError
from motionsynth.core.motion import Motion
from motionsynth.data.preprocess import canonicalise

CYCLE_FRAMES = 125
FEET = ("left", "right")
MIN_STEP_M = 0.05


def _foot_forward(motion: Motion, foot: str) -> np.ndarray:
    """(T,) forward distance (metres) of one ankle ahead of the pelvis."""
    if foot not in FEET:
        raise DataError(f"unknown foot {foot!r}; valid feet: {', '.join(FEET)}")
    canonical = canonicalise(motion, mode="frame")
    s = canonical.skeleton
    return canonical.positions[:, s.index(f"{foot}_ankle"), 0].astype(np.float64)


def stride_period(signal: np.ndarray, fps: float, low_s: float = 0.5, high_s: float = 2.5) -> float | None:
    """Seconds between repeats of a periodic signal (highest autocorrelation peak in range)."""
    x = signal - signal.mean()
    if len(x) < int(2 * low_s * fps) or not np.any(x):
        return None
    spectrum = np.fft.rfft(x, n=2 * len(x))
    autocorrelation = np.fft.irfft(spectrum * np.conj(spectrum))[: len(x)]
    low, high = int(low_s * fps), min(int(high_s * fps), len(x) - 1)
    if high <= low:
        return None
    lag = low + int(np.argmax(autocorrelation[low:high]))
    return lag / fps if autocorrelation[lag] > 0 else None


def heel_strikes(motion: Motion, foot: str = "left") -> np.ndarray:
    """Frame indices of heel strikes of one foot (Zeni et al. 2008).

    A heel strike is where the ankle is furthest ahead of the pelvis, measured in the body's
    own heading-normalised frame, so turns along the path do not disturb it. Peaks closer than
    60 % of the stride period, or smaller than a quarter of the signal's range or than 5 cm
    (swaying while standing), are ignored.
    """
    signal = _foot_forward(motion, foot)
    period = stride_period(signal, motion.fps)
    if period is None:
        return np.zeros(0, dtype=np.int64)
    spread = np.percentile(signal, 95) - np.percentile(signal, 5)
    prominence = max(0.25 * spread, MIN_STEP_M)
    peaks, _ = find_peaks(signal, distance=max(1, int(0.6 * period * motion.fps)), prominence=prominence)
    return peaks.astype(np.int64)


def gait_cycles(
    motion: Motion, foot: str = "left", frames: int = CYCLE_FRAMES, tolerance: float = 0.25
) -> list[Motion]:
    """Heel strike to next heel strike of the same foot, each resampled to ``frames`` frames.

    Cycles whose duration is more than ``tolerance`` (fraction) away from the median are
    dropped: starting, stopping and the odd missed strike. Each cycle keeps real time in its
    fps (``frames / duration``) and records its source span in metadata.
    """
    strikes = heel_strikes(motion, foot)
    if len(strikes) < 2:
        raise DataError(
            f"{motion.source or 'motion'}: found {len(strikes)} heel strikes of the {foot} foot; need 2 for a gait cycle"
        )
    durations = np.diff(strikes)
    median = np.median(durations)
    spline = CubicSpline(np.arange(motion.num_frames), motion.positions.astype(np.float64), axis=0)
    cycles = []
    for start, length in zip(strikes[:-1], durations):
        if abs(length - median) > tolerance * median:
            continue
        times = start + length * np.arange(frames) / frames
        metadata = dict(motion.metadata, cycle_start=int(start), cycle_frames=int(length), source_fps=motion.fps)
        cycles.append(motion.with_positions(spline(times), fps=frames * motion.fps / length, metadata=metadata))
    return cycles


PADDING = ("none", "hold")


def windows(motion: Motion, length: int = CYCLE_FRAMES, stride: int = 25, pad: str = "none") -> list[Motion]:
    """Fixed windows of ``length`` frames every ``stride`` frames (the last partial one dropped).

    A motion shorter than one window is refused, or with ``pad="hold"`` becomes one window:
    its first pose held before it and its last pose after it, the motion in the middle (a
    person standing still before and after the movement; ``padded_before`` / ``padded_after``
    in its metadata). Motions of fewer than 4 frames are refused either way."""
    if length < 1 or stride < 1:
        raise DataError(f"window length and stride must be positive, got {length} and {stride}")
    if pad not in PADDING:
        raise DataError(f"padding must be one of {', '.join(PADDING)}, got {pad!r}")
    if motion.num_frames < length and (pad == "none" or motion.num_frames < 4):
        raise DataError(
            f"{motion.source or 'motion'}: {motion.num_frames} frames is too short for a {length}-frame window"
            + ("" if pad == "none" else " (4 needed to pad)")
        )
    if motion.num_frames < length:
        before = (length - motion.num_frames) // 2
        after = length - motion.num_frames - before
        held = np.concatenate([motion.positions[:1].repeat(before, 0), motion.positions,
                               motion.positions[-1:].repeat(after, 0)])  # fmt: skip
        metadata = dict(motion.metadata, window_start=0, padded_before=before, padded_after=after)
        return [motion.with_positions(held, metadata=metadata, gaps=None)]
    return [
        motion.with_positions(motion.positions[i : i + length], metadata=dict(motion.metadata, window_start=i))
        for i in range(0, motion.num_frames - length + 1, stride)
    ]


def time_normalised(motion: Motion, frames: int = CYCLE_FRAMES) -> list[Motion]:
    """The whole motion resampled to ``frames`` frames (cubic spline), one piece: a short clip
    of one repetition becomes one training window, as a gait cycle does. The piece keeps real
    time in its fps (``frames / duration``)."""
    if motion.num_frames < 4:
        raise DataError(
            f"{motion.source or 'motion'}: {motion.num_frames} frames is too short to time-normalise (4 needed)"
        )
    duration = (motion.num_frames - 1) / motion.fps
    spline = CubicSpline(np.arange(motion.num_frames), motion.positions.astype(np.float64), axis=0)
    times = np.linspace(0, motion.num_frames - 1, frames)
    metadata = dict(motion.metadata, normalised_from_frames=motion.num_frames, source_fps=motion.fps)
    return [motion.with_positions(spline(times), fps=(frames - 1) / duration, metadata=metadata, gaps=None)]
