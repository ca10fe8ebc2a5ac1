"""The Glasgow Body Movement Library as a folder of PTD files.

Layout as downloaded: ``<root>/<subj>_pt/<subj>_<action>_<affect>_<rep>_fin.ptd``; a flat
folder of the same files works too. Every file that is not returned is listed with a reason.
"""

from __future__ import annotations

import csv
import re
import warnings
from collections.abc import Iterable
from dataclasses import dataclass, field, replace
from pathlib import Path

import numpy as np

from motionsynth.core.errors import DataError, LabelError, MotionsynthError
from motionsynth.core.motion import Motion
from motionsynth.core.progress import track
from motionsynth.data.synthetic.library import synthetic_marker
from motionsynth.formats import FORMATS, read_file
from motionsynth.formats.ptd import ACTION_CODES, AFFECT_CODES, MotionFormatWarning, parse_bml_name, read_ptd

ACTIONS = tuple(ACTION_CODES.values())
AFFECTS = tuple(AFFECT_CODES.values())
STATIC_POSE_M = 0.01  # a recording whose markers all move less than this (std, metres) is a static pose


@dataclass
class LibraryScan:
    """Motions read from a library folder and every file left out, with the reason."""

    motions: list[Motion]
    skipped: list[tuple[str, str]] = field(default_factory=list)
    notes: list[tuple[str, str]] = field(default_factory=list)


def _check_values(kind: str, asked: Iterable[str] | None, valid: Iterable[str]) -> set[str] | None:
    if asked is None:
        return None
    asked, valid = set(asked), set(valid)
    unknown = sorted(asked - valid)
    if unknown:
        raise LabelError(f"unknown {kind} {', '.join(map(repr, unknown))}; valid {kind}s: {', '.join(sorted(valid))}")
    return asked


def is_synthetic(motion: Motion) -> bool:
    """True for motions of the built-in synthetic library, in memory or read from its tree."""
    return motion.source == "synthetic" or bool(motion.metadata.get("synthetic"))


def static_pose(motion: Motion, threshold: float = STATIC_POSE_M) -> bool:
    """True when no marker moves more than ``threshold`` metres (std over time)."""
    return float(motion.positions.std(axis=0).max()) < threshold


def read_library(
    root: str | Path,
    *,
    subjects: Iterable[str] | None = None,
    actions: Iterable[str] | None = None,
    affects: Iterable[str] | None = None,
    min_seconds: float = 1.0,
    progress: bool = True,
    fps: float | None = None,
) -> LibraryScan:
    """Read every library recording under ``root`` that passes the filters.

    Args:
        subjects, actions, affects: keep only these values (None keeps all); an unknown
            action or affect, or a subject with no file, is a :class:`LabelError`.
        min_seconds: recordings shorter than this are skipped as too short.
        fps: the files' frame rate when not the library's 60 Hz (:func:`read_ptd`).
    """
    root = Path(root)
    if not root.exists():
        raise MotionsynthError(f"{root} does not exist")
    if not root.is_dir():
        raise MotionsynthError(f"{root} is not a folder")
    files = sorted(root.rglob("*.ptd"), key=lambda p: (p.name, str(p)))
    if not files:
        raise DataError(f"{root} holds no .ptd files (expected <subj>_pt/<subj>_<action>_<affect>_<rep>_fin.ptd)")
    actions = _check_values("action", actions, ACTIONS)
    affects = _check_values("affect", affects, AFFECTS)
    named = [(p, parse_bml_name(p)) for p in files]
    known_subjects = {info["subject"] for _, info in named if info}
    subjects = _check_values("subject", subjects, known_subjects)
    scan = LibraryScan(motions=[])
    synthetic = synthetic_marker(root) is not None
    for path, info in track(named, "reading library", "file", progress):
        if info is None:
            scan.skipped.append(
                (
                    str(path),
                    "unparseable name (expected <subj>_<action>_<affect>_<rep>_fin.ptd with a known action and affect)",
                )
            )
            continue
        if (
            (subjects and info["subject"] not in subjects)
            or (actions and info["action"] not in actions)
            or (affects and info["affect"] not in affects)
        ):
            continue
        _read_one(path, min_seconds, scan, synthetic, fps)
    return scan


def _read_one(path: Path, min_seconds: float, scan: LibraryScan, synthetic: bool, fps: float | None) -> None:
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always", MotionFormatWarning)
        try:
            motion = read_ptd(path, fps)
        except MotionsynthError as error:
            scan.skipped.append((str(path), f"unreadable: {error}"))
            return
    scan.notes.extend((str(path), str(w.message).removeprefix(f"{path}: ")) for w in caught)
    if synthetic:  # a tree written by `motionsynth data synth`: never mistaken for recordings
        motion.metadata["synthetic"] = True
    if static_pose(motion):
        scan.skipped.append((str(path), "static pose (no marker moves more than 1 cm)"))
    elif motion.duration < min_seconds:
        scan.skipped.append((str(path), f"too short ({motion.duration:.2f} s < {min_seconds:g} s)"))
    else:
        scan.motions.append(motion)


SYNTHETIC_PREFIX = "synthetic:"


def is_synthetic_spec(text: str) -> bool:
    """True for ``"synthetic"`` and ``"synthetic:key=value,..."``, the built-in library's names."""
    return text == "synthetic" or text.startswith(SYNTHETIC_PREFIX)


def scan_motions(
    path: str | Path,
    skeleton: str | None = None,
    *,
    pattern: str | None = None,
    read_options: dict | None = None,
    progress: bool = True,
    **filters,
) -> tuple[list[Motion], list, list]:
    """(motions, skipped (file, reason), notes) of a Body Movement Library folder (its own
    file-name labels and checks), an NPZ or other motion file, a folder of motion files (BVH,
    AMC, CSV, NPZ), or the built-in synthetic library (``"synthetic:subjects=30,seed=0"``).

    A folder of PTD files is read as the Body Movement Library (its file names give the labels)
    unless a ``pattern`` or a ``labels.csv`` is given. In a folder of motion files, labels and
    subjects come from the files themselves, then from
    a file-name ``pattern`` such as ``"{subject}_{action}_{rep}"``, then from a ``labels.csv``
    beside them (columns ``file``, ``subject``, ``action`` and optionally ``affect``; ``file``
    relative to the folder or a bare name), each overriding the one before.
    ``read_options``: passed to :func:`motionsynth.formats.read_file` (fps, asf, joint_map,
    up, unit, unit_scale). ``filters``: subjects, actions, affects to keep (None keeps all)."""
    text = str(path)
    if is_synthetic_spec(text):
        from motionsynth.data.synthetic import load_synthetic_spec

        motions = load_synthetic_spec(text[len(SYNTHETIC_PREFIX) :], progress=progress)
    else:
        path = Path(path)
        if not path.exists():
            raise MotionsynthError(f"{path} does not exist")
        options = read_options or {}
        if path.is_dir() and not pattern and not (path / "labels.csv").is_file() and any(path.rglob("*.ptd")):
            scan = read_library(path, progress=progress, fps=options.get("fps"), **filters)
            return scan.motions, scan.skipped, scan.notes
        if path.is_file():
            motions = read_file(path, skeleton, **options)
        else:
            files = sorted(p for p in path.rglob("*") if p.suffix.lower() in FORMATS and p.name != "labels.csv")
            if not files:
                raise DataError(f"{path} holds no motion files ({', '.join(FORMATS)})")
            table = read_labels_table(path / "labels.csv") if (path / "labels.csv").is_file() else {}
            motions = []
            for f in files:
                named = parse_pattern(pattern, f) if pattern else {}
                rows = table.get(f.relative_to(path).as_posix(), table.get(f.name, {}))
                motions += [_labelled(m, {**named, **rows}) for m in read_file(f, skeleton, **options)]
    wanted = [(filters.get("subjects"), lambda m: m.subject), (filters.get("actions"), lambda m: m.labels.get("action")),
              (filters.get("affects"), lambda m: m.labels.get("affect"))]  # fmt: skip
    keep = [m for m in motions if all(not values or get(m) in values for values, get in wanted)]
    if motions and not keep:
        raise MotionsynthError("no motion matches the --subjects / --actions / --affects filters")
    return keep, [], []


def parse_pattern(pattern: str, path: Path) -> dict[str, str]:
    """Fields of a file name (its stem) by a pattern such as ``"{subject}_{action}_{rep}"``;
    {} when the name does not fit (the motion then keeps what its file says)."""
    parts = re.split(r"\{(\w+)\}", pattern)
    regex = "".join(re.escape(p) if i % 2 == 0 else f"(?P<{p}>.+?)" for i, p in enumerate(parts))
    match = re.fullmatch(regex, path.stem)
    return dict(match.groupdict()) if match else {}


def read_labels_table(path: Path) -> dict[str, dict[str, str]]:
    """``labels.csv`` -> {file: {subject, action, affect, ...}}; a malformed table is a DataError."""
    with path.open(newline="") as stream:
        rows = list(csv.DictReader(stream))
    columns = set(rows[0]) if rows else set()
    if not {"file", "action"} <= columns:
        raise DataError(f"{path}: a labels table needs columns file, subject, action (and optionally affect); "
                        f"found {', '.join(sorted(columns)) or 'none'}")  # fmt: skip
    return {
        row["file"].strip(): {k: v.strip() for k, v in row.items() if k != "file" and v and v.strip()} for row in rows
    }


def _labelled(motion: Motion, fields: dict[str, str]) -> Motion:
    """The motion with ``subject`` and label fields from a pattern or table (others to metadata)."""
    if not fields:
        return motion
    labels = {**motion.labels, **{k: v for k, v in fields.items() if k in ("action", "affect")}}
    extra = {k: v for k, v in fields.items() if k not in ("action", "affect", "subject")}
    return replace(motion, labels=labels, subject=fields.get("subject", motion.subject),
                   metadata={**motion.metadata, **extra})  # fmt: skip


def left_out(reasons: list[str], total: int) -> str:
    """One line: how many of ``total`` motions were left out, grouped by reason, e.g. ``left out
    168 of 192 motions: 160 x "N frames is too short for a N-frame window"; 8 x "no affect
    label"`` (numbers become N and file names go, so alike reasons group); "" if none."""
    if not reasons:
        return ""
    kinds: dict[str, int] = {}
    for reason in reasons:
        kind = re.sub(r"^[^:]*\.(ptd|bvh|amc|csv|npz)(\[\d+\])?: ", "", reason, flags=re.IGNORECASE)
        kind = re.sub(r"\S*/[^\s,:]+", "FILE", kind)  # paths inside the reason
        kind = re.sub(r"\d+(\.\d+)?", "N", kind)
        kinds[kind] = kinds.get(kind, 0) + 1
    groups = "; ".join(f'{n} x "{k}"' for k, n in sorted(kinds.items(), key=lambda item: -item[1]))
    return f"left out {len(reasons)} of {total} motions: {groups}"


def summarise(motions: list[Motion], skipped: list[tuple[str, str]] = (), notes: list[tuple[str, str]] = ()) -> dict:
    """The summary ``motionsynth data info --json`` prints: one JSON-ready dict."""
    label_counts: dict[str, dict[str, int]] = {}
    for motion in motions:
        for key, value in motion.labels.items():
            counts = label_counts.setdefault(key, {})
            counts[str(value)] = counts.get(str(value), 0) + 1
    frames = [m.num_frames for m in motions]
    return {
        "motions": len(motions),
        "subjects": sorted({m.subject for m in motions if m.subject}),
        "label_counts": {k: dict(sorted(v.items())) for k, v in sorted(label_counts.items())},
        "frames": int(np.sum(frames)) if frames else 0,
        "frames_per_motion": {"min": min(frames), "max": max(frames)} if frames else None,
        "fps": sorted({m.fps for m in motions}),
        "duration_s": round(float(sum(m.duration for m in motions)), 3),
        "gaps": int(sum(m.gap_count for m in motions)),
        "sources": sorted({"synthetic" if is_synthetic(m) else "file" for m in motions}),
        "skipped": [{"file": f, "reason": r} for f, r in skipped],
        "notes": [{"file": f, "note": n} for f, n in notes],
    }
