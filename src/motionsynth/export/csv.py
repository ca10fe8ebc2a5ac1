"""CSV export: one row per frame, one column per joint coordinate, with a header."""

from __future__ import annotations

import io
from pathlib import Path

import numpy as np

from motionsynth.core.atomic import write_bytes_atomic
from motionsynth.core.motion import Motion


def format_csv(motion: Motion) -> str:
    """Columns ``frame, time_s, <joint>_x, <joint>_y, <joint>_z, ...`` in metres, Z up."""
    header = ["frame", "time_s"] + [f"{name}_{axis}" for name in motion.skeleton.joint_names for axis in "xyz"]
    frames = np.arange(motion.num_frames)
    table = np.column_stack([frames, frames / motion.fps, motion.positions.reshape(motion.num_frames, -1)])
    buffer = io.StringIO()
    np.savetxt(
        buffer,
        table,
        delimiter=",",
        header=",".join(header),
        comments="",
        fmt=["%d", "%.6f"] + ["%.6f"] * (table.shape[1] - 2),
    )
    return buffer.getvalue()


def write_csv(motion: Motion, path: str | Path) -> None:
    write_bytes_atomic(Path(path), format_csv(motion).encode())
