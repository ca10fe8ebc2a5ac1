"""``data prepare``: canonicalise, segment, window, split by subject, fit the normaliser.

A prepared data set is a folder: ``windows.npz`` (the windows in canonical metres and their
labels), ``normaliser.json`` (fitted on the training split only) and ``manifest.json``
(parameters, counts, label vocabularies, skipped motions). docs/data.md describes the keys.
"""

from __future__ import annotations

import json
import time
from collections import Counter
from collections.abc import Sequence
from dataclasses import asdict, dataclass, field, replace
from pathlib import Path

import numpy as np

from motionsynth.core.atomic import atomic_directory
from motionsynth.core.errors import DataError, LabelError, MotionsynthError
from motionsynth.core.motion import Motion
from motionsynth.core.progress import track
from motionsynth.core.skeleton import Skeleton
from motionsynth.data.augment import mirror as mirror_motion
from motionsynth.data.dataset import ControlSpec, PairDataset
from motionsynth.data.library import is_synthetic
from motionsynth.data.normalise import Normaliser
from motionsynth.data.preprocess import canonicalise, resample
from motionsynth.data.segment import gait_cycles, time_normalised, windows
from motionsynth.data.splits import holdout_subjects

FORMAT = "motionsynth-prepared"
VERSION = 2  # 2: windows.npz holds each window's recording
LABEL_FIELDS = ("action", "affect")
UNLABELLED = "none"  # the affect of a motion that has none (data sets labelled by action only)
WINDOW_MODES = ("slide", "cycle", "normalise")


@dataclass(frozen=True)
class PrepareOptions:
    """How motions become windows. Walking is cut into gait cycles, other actions into windows.

    Example (short clips: 60-frame windows, every action time-normalised, one subject held out):
        >>> import motionsynth
        >>> options = motionsynth.PrepareOptions(window=60, normalise_actions=("*",), test_subjects=("muz",))
        >>> data = motionsynth.prepare(motionsynth.load_many("synthetic:subjects=4,seed=0"), options, progress=False)
        >>> data.windows.shape[1:], data.manifest["counts"]["test"]["subjects"]
        ((60, 15, 3), 1)
    """

    fps: float = 30.0
    window: int = 125
    stride: int = 25
    pad: str = "none"  # sliding windows: "hold" pads a motion shorter than a window (data/segment.py::windows)
    cycle_actions: tuple[str, ...] = ("walk",)
    normalise_actions: tuple[str, ...] = ()  # each motion time-normalised to one window; "*": every action
    slide_actions: tuple[str, ...] = ()  # sliding windows even where cycle_actions says otherwise
    foot: str = "left"
    canonical: str = "frame"
    test_subjects: tuple[str, ...] = ()
    test_fraction: float = 0.0
    seed: int = 0
    mirror: bool = False

    def __post_init__(self) -> None:
        if not (self.window >= 2 and self.stride >= 1 and self.fps > 0):
            raise DataError(f"a window needs at least 2 frames, a stride at least 1 and a positive frame rate; "
                            f"got window {self.window}, stride {self.stride}, fps {self.fps:g}")  # fmt: skip


@dataclass
class PreparedData:
    """A prepared data set in memory. ``windows`` is (N, W, J, 3) float32 canonical metres;
    ``recordings`` (N,) names the recording each window was cut from (its mirror included),
    so splits can keep overlapping windows of one recording on one side; ``origin`` (N,) is
    each window's index in the data set a :func:`subset` was taken from (None otherwise)."""

    windows: np.ndarray
    subjects: np.ndarray
    labels: dict[str, np.ndarray]
    split: np.ndarray
    fps: np.ndarray
    normaliser: Normaliser
    skeleton: Skeleton
    manifest: dict = field(default_factory=dict)
    recordings: np.ndarray | None = None
    origin: np.ndarray | None = None

    def __post_init__(self) -> None:
        if self.recordings is None:  # a version-1 folder: grouping by subject is stricter, never leakier
            self.recordings = np.asarray(self.subjects)

    def select(self, split: str) -> np.ndarray:
        if split not in ("train", "test", "all"):
            raise DataError(f"unknown split {split!r}; valid splits: train, test, all")
        return np.arange(len(self.windows)) if split == "all" else np.flatnonzero(self.split == split)

    def control_spec(self, fields: Sequence[str] = ("action",)) -> ControlSpec:
        return ControlSpec(fields=tuple(fields), vocab={f: tuple(v) for f, v in self.manifest["labels"].items()})

    def dataset(self, split: str = "train", control: Sequence[str] = ("action",), **pairs: int) -> PairDataset:
        """Normalised (prior, future, control) pairs of one split; ``pairs`` go to PairDataset."""
        index = self.select(split)
        if index.size == 0:
            raise DataError(f"the {split!r} split of this prepared data set is empty")
        spec = self.control_spec(control)
        controls = np.stack([spec.encode({f: self.labels[f][i] for f in spec.fields}) for i in index])
        return PairDataset(
            self.normaliser.transform(self.windows[index]), controls, self.subjects[index].tolist(), **pairs
        )


def window_mode(action: str, options: PrepareOptions) -> str:
    """How motions of ``action`` become windows: "normalise", "cycle" or "slide"."""
    if action in options.slide_actions:
        return "slide"
    if action in options.normalise_actions:
        return "normalise"
    if action in options.cycle_actions or "*" in options.cycle_actions:
        return "cycle"
    return "normalise" if "*" in options.normalise_actions else "slide"


def parse_window_modes(items: Sequence[str]) -> dict[str, tuple[str, ...]]:
    """``--window-mode`` values ("normalise", "cycle:walk", "slide:knock,lift") -> the
    PrepareOptions fields; a mode without labels applies to every action not named."""
    out: dict[str, list[str]] = {"cycle_actions": [], "normalise_actions": [], "slide_actions": []}
    for item in items:
        mode, _, labels = item.partition(":")
        if mode not in WINDOW_MODES:
            raise DataError(f"--window-mode {item!r}: the mode must be one of {', '.join(WINDOW_MODES)}")
        names = [n.strip() for n in labels.split(",") if n.strip()] or ["*"]
        out[f"{mode}_actions"] += names
    if not out["cycle_actions"] and not items:
        out["cycle_actions"] = ["walk"]
    return {k: tuple(v) for k, v in out.items()}


def _segment(motion: Motion, options: PrepareOptions) -> list[Motion]:
    canonical = canonicalise(motion, mode=options.canonical)
    mode = window_mode(str(motion.labels.get("action")), options)
    if mode == "cycle":
        return gait_cycles(canonical, foot=options.foot, frames=options.window)
    if mode == "normalise":
        return time_normalised(canonical, frames=options.window)
    return windows(resample(canonical, options.fps), length=options.window, stride=options.stride, pad=options.pad)


def _test_subjects(motions: list[Motion], options: PrepareOptions) -> set[str]:
    present = sorted({m.subject for m in motions})
    unknown = sorted(set(options.test_subjects) - set(present))
    if unknown:
        raise LabelError(
            f"unknown test subject {', '.join(map(repr, unknown))}; subjects present: {', '.join(present)}"
        )
    if options.test_subjects:
        return set(options.test_subjects)
    if options.test_fraction > 0:
        return set(holdout_subjects(present, options.test_fraction, options.seed))
    return set()


def segment_all(
    motions: list[Motion], options: PrepareOptions, progress: bool = True
) -> tuple[list[Motion], list[dict]]:
    """All windows of all motions, and the motions that gave none (with the reason)."""
    pieces, skipped = [], []
    for number, motion in enumerate(track(motions, "segmenting", "motion", progress)):
        if "action" not in motion.labels or not motion.subject:
            skipped.append({"source": motion.source, "reason": f"no {'action' if motion.subject else 'subject'} label"})
            continue
        if "affect" not in motion.labels:
            motion = replace(motion, labels={**motion.labels, "affect": UNLABELLED})
        try:
            cut = _segment(motion, options)
        except DataError as error:
            skipped.append({"source": motion.source, "reason": str(error)})
            continue
        name = f"{motion.subject}/{recording_name(motion)}#{number}"
        for piece in cut:  # windows() and gait_cycles() give every piece its own metadata dict
            piece.metadata["motion"] = number
            piece.metadata["recording"] = name
        pieces.extend(cut)
    return pieces, skipped


def recording_name(motion: Motion) -> str:
    """A readable name for a recording: its file's name, or its labels for generated motions."""
    source = Path(motion.source).stem if motion.source and motion.source != "synthetic" else ""
    return source or "-".join(str(motion.labels.get(f, "")) for f in LABEL_FIELDS)


def prepare(
    motions: list[Motion], options: PrepareOptions = PrepareOptions(), *, source: str = "", progress: bool = True
) -> PreparedData:
    """Build a prepared data set in memory (see :func:`save_prepared` to write it).

    Example:
        >>> import motionsynth
        >>> motions = motionsynth.load_many("synthetic:subjects=4,seed=0")
        >>> data = motionsynth.prepare(motions, motionsynth.PrepareOptions(test_fraction=0.25), progress=False)
        >>> data.windows.shape[1:], sorted(set(data.split.tolist())), data.manifest["test_subjects"]
        ((125, 15, 3), ['test', 'train'], ['net'])
    """
    if not motions:
        raise DataError("no motions to prepare")
    skeleton = motions[0].skeleton
    if any(m.skeleton != skeleton for m in motions):
        raise DataError("all motions must share one skeleton; map BVH files with skeleton='bml15'")
    test = _test_subjects(motions, options)
    pieces, skipped = segment_all(motions, options, progress)
    if not pieces:
        raise DataError(
            f"no windows could be cut from {len(motions)} motions; first problem: {skipped[0]['reason'] if skipped else 'none'}"
        )
    if options.mirror:
        pieces += [mirror_motion(p) for p in pieces if p.subject not in test]
    split = np.array(["test" if p.subject in test else "train" for p in pieces])
    if not (split == "train").any():
        raise DataError("every window belongs to a test subject; hold out fewer subjects")
    data = np.stack([p.positions for p in pieces]).astype(np.float32)
    labels = {f: np.array([str(p.labels[f]) for p in pieces]) for f in LABEL_FIELDS}
    normaliser = Normaliser.fit(data[split == "train"])
    manifest = {
        "format": FORMAT,
        "version": VERSION,
        "created": time.strftime("%Y-%m-%dT%H:%M:%S%z"),
        "source": source,
        "data_source": "synthetic" if all(is_synthetic(m) for m in motions) else "files",
        "options": {k: list(v) if isinstance(v, tuple) else v for k, v in asdict(options).items()},
        "skeleton": skeleton.to_dict(),
        "labels": {f: sorted(set(labels[f].tolist())) for f in LABEL_FIELDS},
        "test_subjects": sorted(test),
        "counts": _counts(pieces, split),
        "skipped": skipped,
    }
    return PreparedData(
        windows=data,
        subjects=np.array([p.subject for p in pieces]),
        labels=labels,
        split=split,
        fps=np.array([p.fps for p in pieces], dtype=np.float64),
        normaliser=normaliser,
        skeleton=skeleton,
        manifest=manifest,
        recordings=np.array([p.metadata["recording"] for p in pieces]),
    )


def _counts(pieces: list[Motion], split: np.ndarray) -> dict:
    counts: dict = {"windows": len(pieces), "motions": len({p.metadata.get("motion") for p in pieces})}
    for name in ("train", "test"):
        chosen = [p for p, s in zip(pieces, split) if s == name]
        counts[name] = {
            "windows": len(chosen),
            "subjects": len({p.subject for p in chosen}),
            **{f: dict(sorted(Counter(str(p.labels[f]) for p in chosen).items())) for f in LABEL_FIELDS},
        }
    return counts


def save_prepared(data: PreparedData, out: str | Path, *, overwrite: bool = False) -> Path:
    """Write the folder atomically: it appears complete or not at all.

    Example:
        >>> import tempfile, motionsynth
        >>> folder = tempfile.mkdtemp()
        >>> motions = motionsynth.load_many("synthetic:subjects=4,seed=0")
        >>> data = motionsynth.prepare(motions, motionsynth.PrepareOptions(test_fraction=0.25), progress=False)
        >>> prepared = motionsynth.save_prepared(data, f"{folder}/prepared")
        >>> sorted(p.name for p in prepared.iterdir())
        ['manifest.json', 'normaliser.json', 'windows.npz']
    """
    out = Path(out)
    with atomic_directory(out, overwrite=overwrite) as folder:
        np.savez(
            folder / "windows.npz",
            windows=data.windows,
            subjects=data.subjects,
            split=data.split,
            fps=data.fps,
            recording=data.recordings,
            **({} if data.origin is None else {"origin": data.origin}),
            **{f"label_{k}": v for k, v in data.labels.items()},
        )
        data.normaliser.save(folder / "normaliser.json")
        (folder / "manifest.json").write_text(json.dumps(data.manifest, indent=2))
    return out


def load_prepared(path: str | Path) -> PreparedData:
    """Read a folder written by :func:`save_prepared`.

    Example:
        >>> import tempfile, motionsynth
        >>> folder = tempfile.mkdtemp()
        >>> motions = motionsynth.load_many("synthetic:subjects=4,seed=0")
        >>> data = motionsynth.prepare(motions, motionsynth.PrepareOptions(test_fraction=0.25), progress=False)
        >>> prepared = motionsynth.save_prepared(data, f"{folder}/prepared")
        >>> again = motionsynth.load_prepared(prepared)
        >>> bool((again.windows == data.windows).all()), again.manifest["labels"]["action"]
        (True, ['knock', 'lift', 'throw', 'walk'])
    """
    path = Path(path)
    needed = [path / n for n in ("manifest.json", "windows.npz", "normaliser.json")]
    missing = [p.name for p in needed if not p.is_file()]
    if missing:
        raise MotionsynthError(
            f"{path} is not a prepared data set (missing {', '.join(missing)}); make one with 'motionsynth data prepare'"
        )
    try:
        manifest = json.loads(needed[0].read_text())
        with np.load(needed[1], allow_pickle=False) as archive:
            arrays = {k: archive[k] for k in archive.files}
    except (OSError, ValueError) as error:
        raise MotionsynthError(f"{path}: prepared data set is unreadable ({error})") from None
    if manifest.get("format") != FORMAT or manifest.get("version") not in (1, VERSION):
        raise MotionsynthError(f"{path}: not a version-1 or -{VERSION} {FORMAT} folder")
    return PreparedData(
        windows=arrays["windows"],
        subjects=arrays["subjects"],
        labels={k.removeprefix("label_"): v for k, v in arrays.items() if k.startswith("label_")},
        split=arrays["split"],
        fps=arrays["fps"],
        normaliser=Normaliser.load(needed[2]),
        skeleton=Skeleton.from_dict(manifest["skeleton"]),
        manifest=manifest,
        recordings=arrays.get("recording"),
        origin=arrays.get("origin"),
    )


def subset(data: PreparedData, keep: np.ndarray, test: np.ndarray | None = None, source: str = "") -> PreparedData:
    """The windows ``keep`` (indices) of ``data``, those in ``test`` (indices into ``data``)
    marked as the test split and the rest as train, with the normaliser refitted on the new
    train split: e.g. a generator fold that never sees its held-out subjects or windows."""
    keep = np.asarray(keep)
    is_test = np.isin(keep, np.asarray(test if test is not None else [], dtype=np.int64))
    split = np.where(is_test, "test", "train")
    if not (split == "train").any():
        raise DataError("this subset leaves no training windows")
    windows = data.windows[keep]
    labels = {f: v[keep] for f, v in data.labels.items()}
    subjects = data.subjects[keep]
    counts: dict = {"windows": len(keep)}
    for name in ("train", "test"):
        chosen = split == name
        counts[name] = {
            "windows": int(chosen.sum()),
            "subjects": len(set(subjects[chosen].tolist())),
            **{f: dict(sorted(Counter(v[chosen].tolist()).items())) for f, v in labels.items()},
        }
    manifest = {
        **data.manifest,
        "created": time.strftime("%Y-%m-%dT%H:%M:%S%z"),
        "source": source or data.manifest.get("source", ""),
        "test_subjects": sorted(set(subjects[is_test].tolist()) - set(subjects[~is_test].tolist())),
        "counts": counts,
    }
    return PreparedData(
        windows=windows,
        subjects=subjects,
        labels=labels,
        split=split,
        fps=data.fps[keep],
        normaliser=Normaliser.fit(windows[split == "train"]),
        skeleton=data.skeleton,
        manifest=manifest,
        recordings=data.recordings[keep],
        origin=keep if data.origin is None else data.origin[keep],
    )


def cap_per_group(data: PreparedData, per_group: int | None) -> np.ndarray:
    """At most ``per_group`` evenly spaced windows of each (subject, action, affect)."""
    if per_group is None:
        return np.arange(len(data.windows))
    groups: dict[tuple, list[int]] = {}
    for i, key in enumerate(zip(data.subjects, data.labels["action"], data.labels["affect"], strict=True)):
        groups.setdefault(key, []).append(i)
    keep = []
    for members in groups.values():
        pick = np.linspace(0, len(members) - 1, min(per_group, len(members))).round().astype(int)
        keep.extend(np.asarray(members)[np.unique(pick)].tolist())
    return np.sort(np.array(keep))
