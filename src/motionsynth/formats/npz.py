"""NPZ: one or many motions in one numpy archive, loaded without pickle.

Keys (format version 1): ``positions`` (sum T, J, 3) float32 metres; ``lengths`` (N,) int64
frames per motion; ``fps`` (N,) float64; ``gaps`` (sum T, J) bool; ``skeleton`` JSON text;
``records`` JSON text, a list of N ``{labels, subject, source, metadata}``;
``format_version`` int. All motions in one file share one skeleton.
"""

from __future__ import annotations

import io
import json
import zipfile
from pathlib import Path

import numpy as np

from motionsynth.core.atomic import write_bytes_atomic
from motionsynth.core.errors import MotionFormatError, MotionsynthError
from motionsynth.core.motion import Motion
from motionsynth.core.skeleton import Skeleton

FORMAT_VERSION = 1
KEYS = ("format_version", "positions", "lengths", "fps", "gaps", "skeleton", "records")


def read_npz(path: str | Path) -> list[Motion]:
    """Every motion in a motionsynth NPZ file, in the order they were saved."""
    path = Path(path)
    try:
        with np.load(path, allow_pickle=False) as archive:
            missing = [k for k in KEYS if k not in archive.files]
            if missing:
                raise MotionFormatError(path, f"not a motionsynth NPZ: missing keys {', '.join(missing)}")
            arrays = {k: archive[k] for k in KEYS}
    except (OSError, ValueError, zipfile.BadZipFile, EOFError) as error:
        raise MotionFormatError(path, f"cannot read NPZ ({error})") from None
    version = int(arrays["format_version"])
    if version != FORMAT_VERSION:
        raise MotionFormatError(path, f"NPZ format version {version} is not supported (expected {FORMAT_VERSION})")
    try:
        skeleton = Skeleton.from_dict(json.loads(str(arrays["skeleton"])))
        records = json.loads(str(arrays["records"]))
    except (ValueError, KeyError, TypeError) as error:
        raise MotionFormatError(path, f"field 'skeleton' or 'records' is malformed ({error})") from None
    lengths = arrays["lengths"].astype(np.int64)
    if len(records) != len(lengths) or len(arrays["fps"]) != len(lengths) or lengths.sum() != len(arrays["positions"]):
        raise MotionFormatError(path, "fields 'lengths', 'fps', 'records' and 'positions' disagree in size")
    bounds = np.concatenate([[0], np.cumsum(lengths)])
    motions = []
    for i, record in enumerate(records):
        start, stop = bounds[i], bounds[i + 1]
        try:
            motions.append(
                Motion(
                    positions=arrays["positions"][start:stop],
                    fps=float(arrays["fps"][i]),
                    skeleton=skeleton,
                    labels=dict(record.get("labels", {})),
                    subject=record.get("subject"),
                    source=record.get("source", str(path)),
                    gaps=arrays["gaps"][start:stop],
                    metadata=dict(record.get("metadata", {})),
                )
            )
        except MotionsynthError as error:
            raise MotionFormatError(path, f"motion {i}: {error}") from None
    return motions


def format_npz(motions: list[Motion]) -> bytes:
    if not motions:
        raise MotionsynthError("cannot save an empty list of motions")
    skeleton = motions[0].skeleton
    if any(m.skeleton != skeleton for m in motions):
        raise MotionsynthError("all motions saved in one NPZ must share one skeleton")
    records = [{"labels": m.labels, "subject": m.subject, "source": m.source, "metadata": m.metadata} for m in motions]
    buffer = io.BytesIO()
    np.savez(
        buffer,
        format_version=np.int64(FORMAT_VERSION),
        positions=np.concatenate([m.positions for m in motions]),
        lengths=np.array([m.num_frames for m in motions], dtype=np.int64),
        fps=np.array([m.fps for m in motions], dtype=np.float64),
        gaps=np.concatenate([m.gaps if m.gaps is not None else np.zeros(m.positions.shape[:2], bool) for m in motions]),
        skeleton=np.array(json.dumps(skeleton.to_dict())),
        records=np.array(json.dumps(records, default=_json_default)),
    )
    return buffer.getvalue()


def _json_default(value: object) -> object:
    if isinstance(value, np.generic):
        return value.item()
    if isinstance(value, np.ndarray):
        return value.tolist()
    raise TypeError(f"metadata value of type {type(value).__name__} cannot be saved")


def write_npz(motions: list[Motion], path: str | Path) -> None:
    write_bytes_atomic(Path(path), format_npz(motions))
