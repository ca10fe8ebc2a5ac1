"""The public loading and saving functions (re-exported by ``motionsynth``)."""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path

from motionsynth.core.errors import MotionsynthError
from motionsynth.core.motion import Motion
from motionsynth.data.library import is_synthetic_spec, scan_motions
from motionsynth.formats import read_file, write_file

__all__ = ["is_synthetic_spec", "load", "load_many", "save"]


def load(path: str | Path, skeleton: str | None = None, **options) -> Motion:
    """One motion from a PTD, BVH, AMC or single-motion NPZ file.

    Args:
        skeleton: None keeps the file's skeleton; ``"bml15"`` maps it onto the library's
            15 joints (docs/formats.md lists the joint map).
        unit_scale: BVH and AMC: metres per file unit (BVH: None infers it from stature; AMC:
            None reads the ASF's units).
        asf: AMC only: its skeleton file (default: ``<subject>.asf`` or the only ASF beside it).
        fps, joint_map, up, unit: see :func:`motionsynth.formats.read_file`.

    Example:
        >>> import tempfile, motionsynth
        >>> folder = tempfile.mkdtemp()
        >>> walk = [m for m in motionsynth.load_many("synthetic:subjects=2,seed=0") if m.labels["action"] == "walk"][0]
        >>> motionsynth.save(walk, f"{folder}/walk.ptd")
        >>> motion = motionsynth.load(f"{folder}/walk.ptd")
        >>> motion.positions.shape[1:], motion.fps
        ((15, 3), 60.0)
    """
    motions = read_file(path, skeleton, **options)
    if len(motions) != 1:
        raise MotionsynthError(f"{path} holds {len(motions)} motions; use load_many")
    return motions[0]


def load_many(path: str | Path, skeleton: str | None = None, **options) -> list[Motion]:
    """Every motion in a folder, a multi-motion NPZ, one file, or the built-in synthetic library.

    A folder holding ``.ptd`` files is read as the Body Movement Library (files that cannot be
    used are left out; ``motionsynth data info`` lists them); other folders yield every file of
    a known type. ``"synthetic:subjects=30,seed=0"`` builds the synthetic library.

    Example:
        >>> import motionsynth
        >>> motions = motionsynth.load_many("synthetic:subjects=2,seed=0")
        >>> sorted({m.labels["action"] for m in motions}), sorted({m.subject for m in motions})
        (['knock', 'lift', 'throw', 'walk'], ['muz', 'net'])
    """
    return scan_motions(path, skeleton, progress=False, read_options=options)[0]


def save(motions: Motion | Sequence[Motion], path: str | Path) -> None:
    """Write one motion (PTD, CSV, NPZ) or many (NPZ) by suffix, atomically.

    Example:
        >>> import tempfile, motionsynth
        >>> folder = tempfile.mkdtemp()
        >>> motions = motionsynth.load_many("synthetic:subjects=2,seed=0")
        >>> motionsynth.save(motions[:3], f"{folder}/three.npz")
        >>> len(motionsynth.load_many(f"{folder}/three.npz"))
        3
    """
    write_file(motions, path)
