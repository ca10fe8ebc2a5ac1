"""CSV motion tables: a header, one row per frame, three columns per joint.

The layout ``motionsynth export --format csv`` writes (``frame, time_s, <joint>_x, <joint>_y,
<joint>_z, ...``, metres, Z up) reads back as it was written. Other tables are read too:
- joint columns ``<name>_x`` / ``.x`` / ``:x`` (any case); ``frame`` and other columns ignored;
- a ``time_s`` (or ``time``) column gives the frame rate; where frames were dropped (steps
  longer than 1.5 times the median), the motion is resampled to a uniform rate by linear
  interpolation and the frames inside the holes are marked as gaps, like missing markers;
  without a time column the rate must be given (``fps``);
- ``up="y"`` for Y-up tables, ``unit="mm"`` / ``"cm"`` for other units;
- ``joint_map``: {bml15 joint: column name} (or a TOML file of that table) for tables whose
  joint names the built-in map (formats/jointmap.py) does not know.
A table whose joints are bml15's gets that skeleton; any other keeps its names on a skeleton
whose hierarchy is unknown (every joint hangs from the first), to be mapped onto bml15.
"""

from __future__ import annotations

import csv
import io
import re
import sys
from pathlib import Path

import numpy as np

from motionsynth.core.atomic import write_bytes_atomic
from motionsynth.core.errors import MotionFormatError
from motionsynth.core.motion import Motion, segment_text
from motionsynth.core.skeleton import BML15, Skeleton
from motionsynth.formats.bvh import Y_UP_TO_Z_UP, mirror_map
from motionsynth.formats.text import read_text

if sys.version_info >= (3, 11):
    import tomllib
else:  # pragma: no cover - Python 3.10
    import tomli as tomllib

UNITS = {"m": 1.0, "cm": 0.01, "mm": 0.001}
_COORDINATE = re.compile(r"^(?P<joint>.+?)[_.:](?P<axis>[xyzXYZ])$")
DROPPED = 1.5  # a step this many times the median is a hole of dropped frames


def _joint_columns(header: list[str], path) -> tuple[list[str], list[list[int]]]:
    joints: dict[str, dict[str, int]] = {}
    for i, name in enumerate(header):
        match = _COORDINATE.match(name.strip())
        if match:
            joints.setdefault(match["joint"], {})[match["axis"].lower()] = i
    incomplete = [j for j, axes in joints.items() if set(axes) != {"x", "y", "z"}]
    if incomplete or not joints:
        what = f"joints without all of _x, _y, _z: {', '.join(incomplete)}" if incomplete else "no <joint>_x columns"
        raise MotionFormatError(path, f"header: {what} (expected frame, time_s, <joint>_x, <joint>_y, <joint>_z, ...)")
    return list(joints), [[axes[a] for a in "xyz"] for axes in joints.values()]


def _read_rows(path: Path) -> tuple[list[str], np.ndarray]:
    text = read_text(path, "utf-8-sig")
    rows = [r for r in csv.reader(text.splitlines()) if r and any(c.strip() for c in r)]
    if len(rows) < 2:
        raise MotionFormatError(path, "needs a header line and at least one frame")
    header, width = rows[0], len(rows[0])
    table = np.empty((len(rows) - 1, width))
    for number, row in enumerate(rows[1:], 2):
        if len(row) != width:
            raise MotionFormatError(path, f"line {number}: {len(row)} values, the header has {width}")
        try:
            table[number - 2] = [float(c) for c in row]
        except ValueError:
            raise MotionFormatError(path, f"line {number}: not all values are numbers") from None
    return header, table


def _rate(time: np.ndarray, path) -> float:
    steps = np.diff(time)
    if not np.isfinite(time).all() or (steps <= 0).any():
        bad = int(np.argmax(~np.isfinite(time[1:]) | (steps <= 0))) + 3
        raise MotionFormatError(path, f"line {bad}: time_s must increase from row to row")
    span = float(time[-1] - time[0])  # frames the span holds at the median step, over the span:
    return (round(span * float(np.median(steps)) ** -1)) / span  # exact despite rounded times


def _uniform(time: np.ndarray, positions: np.ndarray, fps: float) -> tuple[np.ndarray, np.ndarray, int]:
    """Positions on a uniform grid at ``fps`` from ``time[0]``, the (T, J) gap mask of frames
    inside holes (steps over DROPPED x the median), and how many frames were missing."""
    count = int(round((time[-1] - time[0]) * fps)) + 1
    grid = time[0] + np.arange(count) / fps
    flat = positions.reshape(len(time), -1)
    resampled = np.stack([np.interp(grid, time, flat[:, c]) for c in range(flat.shape[1])], axis=1)
    step = np.median(np.diff(time))
    after = np.clip(np.searchsorted(time, grid, side="right") - 1, 0, len(time) - 2)
    hole = (time[after + 1] - time[after]) > DROPPED * step
    near = np.minimum(np.abs(grid - time[after]), np.abs(time[after + 1] - grid)) < 0.5 / fps
    gaps = np.repeat((hole & ~near)[:, None], positions.shape[1], axis=1)
    return resampled.reshape(count, *positions.shape[1:]), gaps, max(0, count - len(time))


def read_joint_map(joint_map: dict | str | Path) -> dict[str, str]:
    """{bml15 joint: column name}, from a dict or a TOML file of that one table."""
    if isinstance(joint_map, dict):
        table = joint_map
    else:
        try:
            table = tomllib.loads(Path(joint_map).read_text())
        except (OSError, tomllib.TOMLDecodeError) as error:
            raise MotionFormatError(Path(joint_map), f"not a readable TOML joint map ({error})") from None
    unknown = [k for k in table if k not in BML15.joint_names]
    if unknown or not all(isinstance(v, str) for v in table.values()):
        raise MotionFormatError(
            Path(str(joint_map)) if not isinstance(joint_map, dict) else Path("<joint map>"),
            f"a joint map names bml15 joints ({', '.join(BML15.joint_names)}) and gives each a column name; "
            f"got {', '.join(unknown) or 'a value that is not a name'}",
        )
    return dict(table)


def read_csv(
    path: str | Path,
    *,
    fps: float | None = None,
    joint_map: dict | str | Path | None = None,
    up: str = "z",
    unit: str = "m",
) -> Motion:
    """A motion from a CSV table (see the module's docstring for the columns it reads)."""
    path = Path(path)
    if up not in ("y", "z") or unit not in UNITS:
        raise MotionFormatError(path, f"up must be 'y' or 'z' and unit one of {', '.join(UNITS)}; got {up!r}, {unit!r}")
    header, table = _read_rows(path)
    names, columns = _joint_columns(header, path)
    positions = table[:, np.array(columns)] * UNITS[unit]  # (T, J, 3)
    if not np.isfinite(positions).all():
        raise MotionFormatError(path, "joint coordinates must be finite numbers")
    if up == "y":
        positions = positions @ Y_UP_TO_Z_UP.T
    lowered = [h.strip().lower() for h in header]
    time_column = next((lowered.index(n) for n in ("time_s", "time") if n in lowered), None)
    metadata: dict = {"unit": unit, "up": up}
    gaps = None
    if time_column is None:
        if fps is None:
            raise MotionFormatError(path, "has no time_s column, so its frame rate is unknown: pass fps")
        metadata["fps_source"] = "given"
    else:
        time = table[:, time_column]
        rate = _rate(time, path) if len(time) > 1 else float(fps or 0)
        if fps is None:
            fps = rate
            metadata["fps_source"] = "time_s column (median step)"
        steps = np.diff(time)
        if len(time) > 1 and (steps.max() > DROPPED * np.median(steps) or abs(rate - fps) > 1e-6 * fps):
            positions, gaps, missing = _uniform(time, positions, float(fps))
            metadata["resampled"] = {"from_frames": len(time), "missing_frames": missing}
    if not (fps and np.isfinite(fps) and fps > 0):
        raise MotionFormatError(path, f"frame rate must be a positive number, got {fps}")
    if joint_map is not None:
        wanted = read_joint_map(joint_map)
        absent = [c for c in wanted.values() if c not in names]
        if absent:
            raise MotionFormatError(path, f"joint map names columns the table lacks: {', '.join(absent)}")
        missing = [j for j in BML15.joint_names if j not in wanted]
        if missing:
            raise MotionFormatError(path, f"joint map gives no column for {', '.join(missing)}")
        order = [names.index(wanted[j]) for j in BML15.joint_names]
        positions, names = positions[:, order], list(BML15.joint_names)
        gaps = None if gaps is None else gaps[:, order]
        metadata["joint_map"] = wanted
    if names == list(BML15.joint_names):
        skeleton = BML15
    else:
        skeleton = Skeleton(f"csv:{len(names)}", tuple(names), (-1, *[0] * (len(names) - 1)), mirror_map(names))
        metadata["hierarchy"] = "unknown: every joint hangs from the first"
    return Motion(positions=positions.astype(np.float32), fps=float(fps), skeleton=skeleton, labels={},
                  subject=None, source=str(path), metadata=metadata, gaps=gaps)  # fmt: skip


def format_csv(motion: Motion) -> str:
    """Columns ``frame, time_s, <joint>_x, <joint>_y, <joint>_z, ...`` in metres, Z up; a
    timeline's take has a last column ``segment``, each frame's segment number (0, 1, ...;
    their labels in :func:`format_segments`), which readers of joint columns pass over."""
    header = ["frame", "time_s"] + [f"{name}_{axis}" for name in motion.skeleton.joint_names for axis in "xyz"]
    frames = np.arange(motion.num_frames)
    columns = [frames, frames / motion.fps, motion.positions.reshape(motion.num_frames, -1)]
    formats = ["%d", "%.6f"] + ["%.6f"] * (3 * motion.skeleton.num_joints)
    if motion.segments:
        number = np.zeros(motion.num_frames, dtype=np.int64)
        for i, segment in enumerate(motion.segments):
            number[segment["start_frame"] : segment["end_frame"]] = i
        header, formats = header + ["segment"], formats + ["%d"]
        columns.append(number)
    buffer = io.StringIO()
    np.savetxt(buffer, np.column_stack(columns), delimiter=",", header=",".join(header), comments="", fmt=formats)
    return buffer.getvalue()


def format_segments(motion: Motion) -> str:
    """A timeline take's segments as CSV: ``segment, label, action, affect, start_frame,
    end_frame, start_s, end_s`` (frames of the motion; end exclusive)."""
    buffer = io.StringIO()
    writer = csv.writer(buffer, lineterminator="\n")
    writer.writerow(["segment", "label", "action", "affect", "start_frame", "end_frame", "start_s", "end_s"])
    for i, s in enumerate(motion.segments):
        writer.writerow([i, segment_text(s), s["action"], s.get("affect") or "", s["start_frame"], s["end_frame"],
                         f"{s['start_s']:.6f}", f"{s['end_s']:.6f}"])  # fmt: skip
    return buffer.getvalue()


def write_csv(motion: Motion, path: str | Path) -> None:
    write_bytes_atomic(Path(path), format_csv(motion).encode())
