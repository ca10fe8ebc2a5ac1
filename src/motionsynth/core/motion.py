"""The one in-memory motion type every reader returns and every writer takes."""

from __future__ import annotations

from dataclasses import dataclass, field, replace
from typing import Any

import numpy as np

from motionsynth.core.errors import DataError
from motionsynth.core.skeleton import Skeleton


@dataclass(frozen=True, eq=False)
class Motion:
    """Joint positions over time.

    Attributes:
        positions: (T, J, 3) float32, metres, Z up (docs/conventions.md).
        fps: frames per second.
        skeleton: the joint layout of axis J.
        labels: categorical labels, e.g. ``{"action": "walk", "affect": "neutral"}``.
        subject: subject id, or None when unknown.
        source: where the motion came from: a file path, ``"synthetic"`` or ``"generated"``.
        gaps: (T, J) bool, True where a marker was missing and filled by interpolation; None
            when the source had no gaps.
        metadata: anything else worth keeping (repetition, unit scale, model, seed, ...).
    """

    positions: np.ndarray
    fps: float
    skeleton: Skeleton
    labels: dict[str, Any] = field(default_factory=dict)
    subject: str | None = None
    source: str = ""
    gaps: np.ndarray | None = None
    metadata: dict[str, Any] = field(default_factory=dict)

    def __post_init__(self) -> None:
        positions = np.asarray(self.positions, dtype=np.float32)
        expected = (self.skeleton.num_joints, 3)
        if positions.ndim != 3 or positions.shape[1:] != expected:
            raise DataError(
                f"motion positions must have shape (T, {expected[0]}, 3) for skeleton "
                f"{self.skeleton.name!r}, got {positions.shape}"
            )
        if not np.isfinite(positions).all():
            raise DataError(f"motion from {self.source or 'memory'} holds NaN or Inf positions")
        if not (np.isfinite(self.fps) and self.fps > 0):
            raise DataError(f"motion fps must be a positive number, got {self.fps}")
        object.__setattr__(self, "positions", positions)
        object.__setattr__(self, "fps", float(self.fps))
        if self.gaps is not None:
            gaps = np.asarray(self.gaps, dtype=bool)
            if gaps.shape != positions.shape[:2]:
                raise DataError(f"gap mask must have shape {positions.shape[:2]}, got {gaps.shape}")
            object.__setattr__(self, "gaps", gaps if gaps.any() else None)

    @property
    def num_frames(self) -> int:
        return int(self.positions.shape[0])

    @property
    def duration(self) -> float:
        """Seconds covered by the frames."""
        return self.num_frames / self.fps

    @property
    def segments(self) -> list[dict]:
        """A timeline's take: its segments (labels, start and end frame and second); [] else."""
        return list(self.metadata.get("timeline", []))

    def segment_at(self, seconds: float) -> dict | None:
        """The timeline segment playing at ``seconds`` (the last one from its end on); None
        for a motion that is not a timeline's take."""
        for segment in self.segments:
            if segment["start_s"] <= seconds < segment["end_s"]:
                return segment
        return self.segments[-1] if self.segments and seconds >= self.segments[-1]["end_s"] else None

    @property
    def gap_count(self) -> int:
        """Number of (frame, joint) markers that were missing and filled."""
        return 0 if self.gaps is None else int(self.gaps.sum())

    def with_positions(self, positions: np.ndarray, fps: float | None = None, **changes: Any) -> Motion:
        """A copy with new positions (T', J, 3); the gap mask is dropped when timing changes."""
        positions = np.asarray(positions, dtype=np.float32)
        same_timing = positions.shape[0] == self.num_frames and fps is None
        changes.setdefault("gaps", self.gaps if same_timing else None)
        return replace(self, positions=positions, fps=self.fps if fps is None else fps, **changes)

    def describe(self) -> str:
        labels = ", ".join(f"{k}={v}" for k, v in sorted(self.labels.items()))
        return (
            f"{self.subject or '?'} [{labels}] {self.num_frames} frames at {self.fps:g} fps "
            f"({self.duration:.1f} s) from {self.source or 'memory'}"
        )


def segment_text(segment: dict) -> str:
    """A timeline segment's labels as every output writes them: ``knock`` or ``walk@sad``."""
    return str(segment["action"]) + (f"@{segment['affect']}" if segment.get("affect") else "")
