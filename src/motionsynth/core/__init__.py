"""Core types shared by every layer: errors, skeletons, motions, gap handling."""

from motionsynth.core.errors import (
    ConfigError,
    DataError,
    LabelError,
    MotionFormatError,
    MotionsynthError,
)
from motionsynth.core.motion import Motion
from motionsynth.core.skeleton import BML15, Skeleton, get_skeleton

__all__ = [
    "BML15",
    "ConfigError",
    "DataError",
    "LabelError",
    "Motion",
    "MotionFormatError",
    "MotionsynthError",
    "Skeleton",
    "get_skeleton",
]
