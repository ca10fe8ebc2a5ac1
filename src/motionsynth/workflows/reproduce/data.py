"""Stage 1: the motions (built-in synthetic library, or ``--data``: a Body Movement Library
folder, a motion file or a folder of them) cut into windows (125 frames unless ``--window``)."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from motionsynth.core.errors import DataError
from motionsynth.data.library import left_out, scan_motions
from motionsynth.data.prepare import (
    PreparedData,
    PrepareOptions,
    cap_per_group,
    load_prepared,
    parse_window_modes,
    prepare,
    save_prepared,
    subset,
)
from motionsynth.workflows.reproduce.context import Context


def is_prepared(ctx: Context) -> bool:
    return (ctx.out / "data" / "prepared" / "manifest.json").is_file()


def read_motions(ctx: Context, data: str | Path | None) -> tuple[list, list]:
    """(motions, skipped (file, reason)): the built-in library, or ``--data`` read as
    ``scan_motions`` reads it; data with no readable motion is a DataError."""
    if data is None:
        from motionsynth.data.synthetic import SyntheticSpec, load_synthetic

        return load_synthetic(SyntheticSpec(subjects=ctx.preset.subjects), progress=ctx.progress), []
    motions, skipped, _ = scan_motions(data, pattern=ctx.pattern, read_options=ctx.read_options, progress=ctx.progress)
    if not motions:
        raise DataError(f"--data {data}: no motions could be read from it")
    return motions, skipped


def prepared_windows(ctx: Context, data: str | Path | None, scanned: tuple[list, list] | None = None) -> PreparedData:
    """The prepared windows in ``out/data/prepared``: read back, or made from ``scanned``
    (what :func:`read_motions` returned) or from the data read now."""
    path = ctx.out / "data" / "prepared"
    if is_prepared(ctx):
        return load_prepared(path)
    motions, skipped = scanned if scanned is not None else read_motions(ctx, data)
    options = PrepareOptions(window=ctx.window, pad=ctx.pad, **parse_window_modes(ctx.window_modes))
    full = prepare(motions, options, source=ctx.source, progress=ctx.progress)
    full.manifest["skipped"] = [{"source": f, "reason": r} for f, r in skipped] + full.manifest["skipped"]
    if full.manifest["skipped"]:
        ctx.say("  " + left_out([item["reason"] for item in full.manifest["skipped"]], len(motions) + len(skipped)))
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
        "seed_frames": ctx.seed_frames,
        "left_out": data.manifest.get("skipped", []),
        "window_modes": list(ctx.window_modes) or ["cycle:walk", "slide"],
        "fps_by_action": {
            a: float(np.median(data.fps[data.labels["action"] == a])) for a in sorted(set(data.labels["action"]))
        },
    }
