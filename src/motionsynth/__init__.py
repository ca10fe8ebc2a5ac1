"""motionsynth: controllable human motion synthesis (Attention WGAN-GP) and its evaluation."""

from motionsynth.api import load, load_many, save
from motionsynth.core import (
    BML15,
    ConfigError,
    DataError,
    LabelError,
    Motion,
    MotionFormatError,
    MotionsynthError,
    Skeleton,
    get_skeleton,
)

__version__ = "0.1.0"

__all__ = [
    "BML15",
    "ConfigError",
    "DataError",
    "LabelError",
    "Motion",
    "MotionFormatError",
    "MotionsynthError",
    "Skeleton",
    "__version__",
    "get_skeleton",
    "load",
    "load_many",
    "save",
]
