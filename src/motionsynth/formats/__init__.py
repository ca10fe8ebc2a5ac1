"""File formats, chosen by suffix through one registry: PTD, BVH, ASF/AMC (read), CSV, NPZ.

Readers convert units and axes at the edge and return :class:`~motionsynth.core.Motion` in
metres, Z up (docs/conventions.md).
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass
from pathlib import Path

from motionsynth.core.errors import MotionFormatError, MotionsynthError
from motionsynth.core.motion import Motion
from motionsynth.core.skeleton import get_skeleton
from motionsynth.formats.asfamc import read_amc
from motionsynth.formats.bvh import read_bvh
from motionsynth.formats.csvtable import read_csv, write_csv
from motionsynth.formats.jointmap import map_to_bml15
from motionsynth.formats.npz import read_npz, write_npz
from motionsynth.formats.ptd import read_ptd, write_ptd


@dataclass(frozen=True)
class Format:
    name: str
    read: Callable[..., list[Motion]]  # read(path, **options): only the ``options`` below, where given
    write: Callable[[list[Motion], Path], None] | None
    options: tuple[str, ...] = ()  # the reading options (READ_OPTIONS) this format uses


def _one(write, kind: str):
    """A writer of one motion per file."""

    def write_one(motions: list[Motion], path: Path) -> None:
        if len(motions) != 1:
            raise MotionsynthError(
                f"{path}: a {kind} file holds one motion, got {len(motions)}; save them as .npz or one file each"
            )
        write(motions[0], path)

    return write_one


FORMATS: dict[str, Format] = {
    ".ptd": Format("PTD (Body Movement Library)", lambda p, **o: [read_ptd(p, **o)], _one(write_ptd, "PTD"), ("fps",)),
    ".bvh": Format("BVH (Biovision hierarchy)", lambda p, **o: [read_bvh(p, **o)], None, ("unit_scale",)),
    ".amc": Format("AMC (Acclaim motion, skeleton from the ASF beside it)", lambda p, **o: [read_amc(p, **o)], None,
                   ("asf", "fps", "unit_scale")),
    ".csv": Format("CSV table (frame, time_s, <joint>_x, ...)", lambda p, **o: [read_csv(p, **o)],
                   _one(write_csv, "CSV"), ("fps", "joint_map", "up", "unit")),
    ".npz": Format("motionsynth NPZ", read_npz, write_npz),
}  # fmt: skip


def format_for(path: Path) -> Format:
    suffix = path.suffix.lower()
    try:
        return FORMATS[suffix]
    except KeyError:
        raise MotionFormatError(
            path, f"unknown file type {suffix or '(none)'!r}; known: {', '.join(FORMATS)}"
        ) from None


def _to_skeleton(motion: Motion, skeleton: str | None) -> Motion:
    if skeleton is None:
        return motion
    get_skeleton(skeleton)  # an unknown name fails with the list of known ones
    return map_to_bml15(motion)


READ_OPTIONS = ("unit_scale", "asf", "fps", "joint_map", "up", "unit")


def read_file(path: str | Path, skeleton: str | None = None, **options) -> list[Motion]:
    """All motions in one file; ``skeleton="bml15"`` maps other skeletons onto the library's.

    ``options``, each used by the formats it applies to and ignored by the others (so a folder
    of mixed files reads with one set): ``unit_scale`` (BVH, AMC: metres per file unit),
    ``asf`` (AMC: its skeleton file), ``fps`` (the frame rate of formats that carry none: PTD,
    read as 60 Hz otherwise; AMC, 120 Hz; CSV without a time column), ``joint_map``, ``up``,
    ``unit`` (CSV: docs/formats.md)."""
    path = Path(path)
    if not path.exists():
        raise MotionsynthError(f"{path} does not exist")
    if path.is_dir():
        raise MotionsynthError(f"{path} is a folder; use load_many for folders")
    unknown = sorted(set(options) - set(READ_OPTIONS))
    if unknown:
        raise MotionsynthError(f"unknown reading option {unknown[0]!r}; valid: {', '.join(READ_OPTIONS)}")
    fmt = format_for(path)
    motions = fmt.read(path, **{k: v for k, v in options.items() if v is not None and k in fmt.options})
    return [_to_skeleton(m, skeleton) for m in motions]


def write_file(motions: Motion | Sequence[Motion], path: str | Path) -> None:
    """Write one or many motions by suffix; nothing is left half-written on failure."""
    path = Path(path)
    fmt = format_for(path)
    if fmt.write is None:
        raise MotionsynthError(
            f"{path}: writing {fmt.name} is not supported; known writable types: "
            + ", ".join(s for s, f in FORMATS.items() if f.write)
        )
    items = [motions] if isinstance(motions, Motion) else list(motions)
    fmt.write(items, path)


__all__ = ["FORMATS", "READ_OPTIONS", "Format", "format_for", "map_to_bml15", "read_file", "write_file"]
