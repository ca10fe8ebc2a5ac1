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

# Entry points a notebook wants, imported on first use (so `import motionsynth` stays light):
# motionsynth.Synthesizer.from_run(run).sample(timeline="walk:4,knock:3"), motionsynth.train(...), ...
_LAZY = {
    "Synthesizer": "motionsynth.generation",
    "Config": "motionsynth.training.config",
    "train": "motionsynth.training.run",
    "resume": "motionsynth.training.run",
    "prepare": "motionsynth.data.prepare",
    "PrepareOptions": "motionsynth.data.prepare",
    "save_prepared": "motionsynth.data.prepare",
    "load_prepared": "motionsynth.data.prepare",
    "compare": "motionsynth.workflows.compare",
    "reproduce": "motionsynth.workflows.reproduce",
    "evaluate_run": "motionsynth.workflows.reproduce",
}


def __getattr__(name: str):
    if name in _LAZY:
        import importlib

        return getattr(importlib.import_module(_LAZY[name]), name)
    raise AttributeError(f"module 'motionsynth' has no attribute {name!r}")


__all__ = [
    *_LAZY,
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
