"""PTD, the Body Movement Library's own format (Ma, Paterson & Pollick 2006).

ASCII. Line 1: the frame count Nt. Then one frame per line: 15 joints x (x, y, z) in inches,
Z up, 60 Hz, joint order of :data:`motionsynth.core.skeleton.BML15`. Markers missing in the
recording are written as (0, 0, 0).

Numbers are parsed by ``numpy.loadtxt`` (C); when it refuses a file, a line-by-line pass finds
and names the offending line. docs/formats.md records what we measured against alternatives.
"""

from __future__ import annotations

import io
import json
import re
import warnings
from dataclasses import replace
from pathlib import Path

import numpy as np

from motionsynth.core.atomic import write_bytes_atomic
from motionsynth.core.errors import MotionFormatError
from motionsynth.core.gaps import fill_gaps, missing_markers
from motionsynth.core.motion import Motion
from motionsynth.core.skeleton import BML15

INCH = 0.0254  # metres per inch
PTD_FPS = 60.0
MAX_INCHES = 1e6  # a coordinate beyond this (25 km) is a broken number, e.g. 3E45, not a marker
VALUES_PER_FRAME = BML15.num_joints * 3

ACTION_CODES = {"walk": "walk", "knock": "knock", "lift": "lift", "throw": "throw"}
AFFECT_CODES = {"an": "angry", "ha": "happy", "nu": "neutral", "sa": "sad"}
_NAME = re.compile(r"^(?P<subject>[a-z]+)_(?P<action>[a-z]+)_(?P<affect>[a-z]+)_(?P<rep>\d+)_fin$")


class MotionFormatWarning(UserWarning):
    """A file that parsed but is not quite what its format promises (e.g. extra frame lines)."""


def parse_bml_name(path: str | Path) -> dict | None:
    """Labels from a library file name ``<subj>_<action>_<affect>_<rep>_fin.ptd``.

    Returns ``{"subject", "action", "affect", "repetition"}`` or None when the name does not
    follow the library's naming or uses an unknown action or affect code.
    """
    match = _NAME.match(Path(path).stem)
    if not match or match["action"] not in ACTION_CODES or match["affect"] not in AFFECT_CODES:
        return None
    return {
        "subject": match["subject"],
        "action": ACTION_CODES[match["action"]],
        "affect": AFFECT_CODES[match["affect"]],
        "repetition": int(match["rep"]),
    }


def bml_file_name(subject: str, action: str, affect: str, repetition: int) -> str:
    """The library's file name for a recording (inverse of :func:`parse_bml_name`)."""
    affect_code = {v: k for k, v in AFFECT_CODES.items()}[affect]
    return f"{subject}_{action}_{affect_code}_{repetition}_fin.ptd"


def _careful_frames(lines: list[bytes], path: object, first_line: int) -> np.ndarray:
    """Line-by-line parse that names the first bad line; (N, 45) float64."""
    frames = np.empty((len(lines), VALUES_PER_FRAME))
    for offset, line in enumerate(lines):
        number = first_line + offset
        tokens = line.split()
        if len(tokens) != VALUES_PER_FRAME:
            raise MotionFormatError(
                path,
                f"expected {VALUES_PER_FRAME} numbers (15 joints x 3), found {len(tokens)}",
                line=number,
            )
        try:
            frames[offset] = [float(t) for t in tokens]
        except ValueError:
            bad = next(t for t in tokens if not _is_float(t))
            raise MotionFormatError(path, f"{bad.decode('ascii', 'replace')!r} is not a number", line=number) from None
        if not np.isfinite(frames[offset]).all():
            raise MotionFormatError(path, "NaN or Inf coordinate", line=number)
    return frames


def _is_float(token: bytes) -> bool:
    try:
        float(token)
    except ValueError:
        return False
    return True


def parse_ptd(data: bytes, path: object = "<bytes>") -> np.ndarray:
    """Parse PTD bytes to (Nt, 45) float64 inches, exactly as written; raises MotionFormatError."""
    header_end = data.find(b"\n")
    header = data if header_end < 0 else data[:header_end]
    try:
        frame_count = int(header.strip())
    except ValueError:
        shown = header[:40].decode("ascii", "replace")
        raise MotionFormatError(path, f"header must be the frame count, got {shown!r}", 1) from None
    if frame_count < 1:
        raise MotionFormatError(path, f"frame count must be at least 1, got {frame_count}", 1)
    body = b"" if header_end < 0 else data[header_end + 1 :]
    lines = body.split(b"\n")
    while lines and not lines[-1].strip():
        lines.pop()
    if len(lines) < frame_count:
        raise MotionFormatError(path, f"header promises {frame_count} frames but the file holds {len(lines)}")
    if len(lines) > frame_count:
        warnings.warn(
            f"{path}: header says {frame_count} frames but {len(lines)} frame lines follow; "
            f"using the first {frame_count}",
            MotionFormatWarning,
            stacklevel=3,
        )
        lines = lines[:frame_count]
    if any(not line.strip() for line in lines):
        return _careful_frames(lines, path, first_line=2)  # names the blank line
    try:
        frames = np.loadtxt(
            io.BytesIO(b"\n".join(lines)),
            dtype=np.float64,
            comments=None,
            ndmin=2,
            encoding="latin-1",
        )
    except ValueError:
        frames = None
    if frames is None or frames.shape != (frame_count, VALUES_PER_FRAME):
        return _careful_frames(lines, path, first_line=2)
    if not np.isfinite(frames).all():
        row = int(np.flatnonzero(~np.isfinite(frames).all(axis=1))[0])
        raise MotionFormatError(path, "NaN or Inf coordinate", line=row + 2)
    return frames


_RATE_IN_NAME = re.compile(r"(?<![\d.])(\d+(?:\.\d+)?)[ _-]?(?:fps|hz)(?![a-z])", re.IGNORECASE)


def stated_rate(path: str | Path) -> tuple[float, str] | None:
    """The frame rate a PTD's surroundings state, as (Hz, where): a sidecar ``<stem>.json``
    with ``"fps"`` beside it, else a rate in its name (``walk_30fps.ptd``, ``x-120Hz.ptd``);
    None when neither says. A sidecar that is not JSON with a positive ``fps`` is an error."""
    path = Path(path)
    sidecar = path.with_suffix(".json")
    if sidecar.is_file():
        try:
            fps = float(json.loads(sidecar.read_text())["fps"])
        except (ValueError, KeyError, TypeError) as error:
            raise MotionFormatError(sidecar, f'a PTD sidecar must be JSON with a positive "fps" ({error})') from None
        if not fps > 0:
            raise MotionFormatError(sidecar, f'a PTD sidecar must be JSON with a positive "fps", got {fps:g}')
        return fps, f"sidecar {sidecar.name}"
    match = _RATE_IN_NAME.search(path.stem)
    return (float(match[1]), "name") if match and float(match[1]) > 0 else None


def read_ptd(path: str | Path, fps: float | None = None) -> Motion:
    """Read a PTD file: metres, Z up, gaps filled and counted, labels from the name.

    PTD carries no frame rate. It is ``fps`` when given, else a sidecar ``<stem>.json``'s
    ``"fps"``, else the library's 60 Hz; a rate stated by the name or sidecar that differs from
    the one used is a :class:`MotionFormatWarning` (the clip would play at the wrong speed)."""
    path = Path(path)
    try:
        motion = ptd_motion(path.read_bytes(), path)
    except OSError as error:
        raise MotionFormatError(path, f"cannot read file ({error.strerror or error})") from None
    stated = stated_rate(path)
    source = "given" if fps is not None else "library"
    if fps is None and stated and stated[1] != "name":
        fps, source = stated[0], "sidecar"
    used = PTD_FPS if fps is None else float(fps)
    if stated and abs(stated[0] - used) > 1e-6 * used:
        why = "given" if source == "given" else "the library's rate, as PTD carries none"
        warnings.warn(f"{path}: read at {used:g} Hz ({why}) but its {stated[1]} says {stated[0]:g} Hz; "
                      f"give --source-fps {stated[0]:g} if that is its rate", MotionFormatWarning, stacklevel=2)  # fmt: skip
    if source == "library":
        return motion
    return replace(motion, fps=used, metadata={**motion.metadata, "fps_source": source})


def ptd_motion(data: bytes, path: str | Path) -> Motion:
    """The Motion held by PTD bytes; ``path`` names it in errors and gives its labels."""
    inches = parse_ptd(data, path).reshape(-1, BML15.num_joints, 3)
    beyond = np.abs(inches) > MAX_INCHES
    if beyond.any():
        frame = int(np.flatnonzero(beyond.any(axis=(1, 2)))[0])
        value = float(inches[frame][beyond[frame]][0])
        raise MotionFormatError(path, f"coordinate {value:g} is beyond {MAX_INCHES:g} inches (25 km)", line=frame + 2)
    gaps = missing_markers(inches)
    if gaps.all(axis=0).any():
        joint = BML15.joint_names[int(np.flatnonzero(gaps.all(axis=0))[0])]
        raise MotionFormatError(path, f"joint {joint!r} is (0, 0, 0), i.e. missing, in every frame")
    positions = fill_gaps(inches * INCH, gaps, name=str(path))
    info = parse_bml_name(path) or {}
    labels = {k: info[k] for k in ("action", "affect") if k in info}
    metadata = {"repetition": info["repetition"]} if "repetition" in info else {}
    return Motion(
        positions=positions,
        fps=PTD_FPS,
        skeleton=BML15,
        labels=labels,
        subject=info.get("subject"),
        source=str(path),
        gaps=gaps,
        metadata=metadata,
    )


def format_ptd(motion: Motion) -> bytes:
    """PTD bytes for a bml15 motion at the precision the library prints (6 significant digits).

    Markers flagged in ``motion.gaps`` are written as (0, 0, 0), as the library does.
    """
    if motion.skeleton.joint_names != BML15.joint_names:
        raise MotionFormatError(
            motion.source or "motion",
            f"PTD holds the 15-joint bml15 layout; this motion uses {motion.skeleton.name!r} "
            "(map it with skeleton='bml15' when loading)",
        )
    inches = motion.positions.astype(np.float64) / INCH
    if motion.gaps is not None:
        inches[motion.gaps] = 0.0
    flat = inches.reshape(motion.num_frames, VALUES_PER_FRAME)
    row_format = "%.6g " * VALUES_PER_FRAME  # one C-level format per row: 2.5x faster than per value
    rows = "\n".join(row_format % tuple(row) for row in flat.tolist())
    return f"{motion.num_frames}\n{rows}\n".encode("ascii")


def write_ptd(motion: Motion, path: str | Path) -> None:
    write_bytes_atomic(Path(path), format_ptd(motion))
