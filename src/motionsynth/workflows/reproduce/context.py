"""What every stage of a reproduction shares: where it writes, how it talks, its rank, and
the stamps that tie each derived file to what made it."""

from __future__ import annotations

import hashlib
import json
import time
from dataclasses import dataclass, field
from pathlib import Path

from motionsynth.workflows.reproduce.presets import Preset


@dataclass
class Context:
    out: Path
    preset: Preset
    label: str
    strict: bool
    progress: bool
    source: str
    scarcity_generators: str = "subset"  # "subset" (fair) or "full" (the first version's)
    data_stamp: str = ""  # of data/prepared/windows.npz
    window_modes: tuple[str, ...] = ()  # --window-mode values (data/prepare.py::parse_window_modes)
    window: int = 125  # --window: frames per window
    seed_frames: int = 25  # --seed-frames: the generators' seed (and chunk) length
    pad: str = "none"  # --pad: sliding windows of motions shorter than one (data/segment.py::windows)
    pattern: str | None = None  # --pattern: labels from file names (data/library.py::parse_pattern)
    read_options: dict = field(default_factory=dict)  # formats.read_file options (--source-fps, --asf, ...)
    timings: dict = field(default_factory=dict)
    rank: int = 0
    world: int = 1

    @property
    def main(self) -> bool:
        return self.rank == 0

    def say(self, text: str) -> None:
        if self.progress and self.main:
            print(text, flush=True)

    def barrier(self) -> None:
        if self.world > 1:
            import torch.distributed as dist

            dist.barrier()

    def mine(self, items: list) -> list:
        """This rank's share of ``items`` (every item, alone)."""
        return items[self.rank :: self.world]

    def relative(self, path: Path) -> str:
        """``path`` relative to the output folder (for messages)."""
        return str(Path(path).resolve().relative_to(self.out.resolve()))

    def timed(self, stage: str, fn, *args):
        """``fn(*args)``, its wall time added to ``timings[stage]``."""
        started = time.time()
        value = fn(*args)
        self.timings[stage] = self.timings.get(stage, 0.0) + time.time() - started
        return value


def file_stamp(*paths: Path) -> str:
    """A short hash of files' contents: what a derived file was made from."""
    h = hashlib.sha256()
    for path in paths:
        h.update(Path(path).read_bytes())
    return h.hexdigest()[:16]


def value_stamp(value) -> str:
    """A short hash of a JSON-able value."""
    return hashlib.sha256(json.dumps(value, sort_keys=True, default=str).encode()).hexdigest()[:16]


def read_if_fresh(path: Path, stamp: str) -> dict | None:
    """A JSON result written with :func:`stamped` from the same inputs, else None."""
    if not path.is_file():
        return None
    try:
        stored = json.loads(path.read_text())
    except ValueError:
        return None
    return stored.get("result") if stored.get("made_from") == stamp else None


def stamped(result: dict, stamp: str) -> bytes:
    return json.dumps({"made_from": stamp, "result": result}, indent=1).encode()
