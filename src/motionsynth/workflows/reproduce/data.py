"""Stage 1: the library (built-in synthetic, or a folder) cut into 125-frame windows."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from motionsynth.core.errors import DataError
from motionsynth.data.prepare import (
    PreparedData,
    PrepareOptions,
    cap_per_group,
    load_prepared,
    prepare,
    save_prepared,
    subset,
)
from motionsynth.workflows.reproduce.context import Context


def prepared_windows(ctx: Context, data: str | Path | None) -> PreparedData:
    path = ctx.out / "data" / "prepared"
    if (path / "manifest.json").is_file():
        return load_prepared(path)
    if data is None:
        from motionsynth.data.synthetic import SyntheticSpec, load_synthetic

        motions = load_synthetic(SyntheticSpec(subjects=ctx.preset.subjects), progress=ctx.progress)
    else:
        from motionsynth.data.library import read_library

        motions = read_library(data, progress=ctx.progress).motions
        if not motions:
            raise DataError(f"--data {data}: no motions could be read from it")
    full = prepare(motions, PrepareOptions(), source=ctx.source, progress=ctx.progress)
    keep = cap_per_group(full, ctx.preset.windows_per_group)
    capped = subset(full, keep, source=ctx.source)
    capped.origin = None  # the capped set is the reference every later index points into
    path.parent.mkdir(parents=True, exist_ok=True)
    return load_prepared(save_prepared(capped, path, overwrite=True))


def describe(ctx: Context, data: PreparedData) -> dict:
    synthetic = data.manifest.get("data_source") == "synthetic"
    return {
        "source": ctx.source,
        "synthetic": synthetic,
        "windows": int(len(data.windows)),
        "recordings": len(set(data.recordings.tolist())),
        "subjects": sorted(set(data.subjects.tolist())),
        "per_label": {f: dict(zip(*np.unique(v, return_counts=True))) for f, v in data.labels.items()},
        "windows_per_group_cap": ctx.preset.windows_per_group,
        "window_frames": int(data.windows.shape[1]),
        "fps_by_action": {
            a: float(np.median(data.fps[data.labels["action"] == a])) for a in sorted(set(data.labels["action"]))
        },
    }
