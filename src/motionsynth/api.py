"""The public loading and saving functions (re-exported by ``motionsynth``)."""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path

from motionsynth.core.errors import DataError, MotionsynthError
from motionsynth.core.motion import Motion
from motionsynth.formats import FORMATS, read_file, write_file

SYNTHETIC_PREFIX = "synthetic:"


def is_synthetic_spec(text: str) -> bool:
    """True for ``"synthetic"`` and ``"synthetic:key=value,..."``, the built-in library's names."""
    return text == "synthetic" or text.startswith(SYNTHETIC_PREFIX)


def load(
    path: str | Path, skeleton: str | None = None, *, unit_scale: float | None = None, asf: str | Path | None = None
) -> Motion:
    """One motion from a PTD, BVH, AMC or single-motion NPZ file.

    Args:
        skeleton: None keeps the file's skeleton; ``"bml15"`` maps it onto the library's
            15 joints (docs/formats.md lists the joint map).
        unit_scale: BVH and AMC: metres per file unit (BVH: None infers it from stature; AMC:
            None reads the ASF's units).
        asf: AMC only: its skeleton file (default: ``<subject>.asf`` or the only ASF beside it).
    """
    motions = read_file(path, skeleton, unit_scale=unit_scale, asf=asf)
    if len(motions) != 1:
        raise MotionsynthError(f"{path} holds {len(motions)} motions; use load_many")
    return motions[0]


def load_many(path: str | Path, skeleton: str | None = None) -> list[Motion]:
    """Every motion in a folder, a multi-motion NPZ, one file, or the built-in synthetic library.

    A folder holding ``.ptd`` files is read as the Body Movement Library (files that cannot be
    used are left out; ``motionsynth data info`` lists them); other folders yield every file of
    a known type. ``"synthetic:subjects=30,seed=0"`` builds the synthetic library.
    """
    text = str(path)
    if is_synthetic_spec(text):
        from motionsynth.data.synthetic import load_synthetic_spec

        return load_synthetic_spec(text[len(SYNTHETIC_PREFIX) :])
    path = Path(path)
    if not path.exists():
        raise MotionsynthError(f"{path} does not exist")
    if path.is_file():
        return read_file(path, skeleton)
    if any(path.rglob("*.ptd")):
        from motionsynth.data.library import read_library

        return read_library(path).motions
    files = sorted(p for p in path.rglob("*") if p.suffix.lower() in FORMATS)
    if not files:
        raise DataError(f"{path} holds no motion files ({', '.join(FORMATS)})")
    return [m for f in files for m in read_file(f, skeleton)]


def save(motions: Motion | Sequence[Motion], path: str | Path) -> None:
    """Write one motion (PTD, NPZ) or many (NPZ) by suffix, atomically."""
    write_file(motions, path)
