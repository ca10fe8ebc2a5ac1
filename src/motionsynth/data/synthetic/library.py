"""The built-in synthetic library: Body-Movement-Library-shaped, generated on the fly.

Every Motion it makes has ``source == "synthetic"``; a PTD tree written by
:func:`write_synthetic_tree` carries a ``synthetic.json`` marker that the library reader turns
back into ``metadata["synthetic"] = True``. Each recording has its own seed (library seed,
subject, action, affect, repetition), so recordings are generated one at a time in bounded
memory and any one of them can be regenerated alone.
"""

from __future__ import annotations

import functools
import hashlib
import json
import multiprocessing
import os
import sys
from collections.abc import Iterator
from concurrent.futures import ProcessPoolExecutor
from dataclasses import asdict, dataclass, fields
from pathlib import Path

import numpy as np
from scipy.ndimage import uniform_filter1d

from motionsynth.core.atomic import atomic_directory, write_bytes_atomic
from motionsynth.core.errors import ConfigError
from motionsynth.core.gaps import fill_gaps
from motionsynth.core.motion import Motion
from motionsynth.core.progress import Bar
from motionsynth.core.skeleton import BML15
from motionsynth.data.synthetic import variants
from motionsynth.data.synthetic.actions import AFFECTS, arm_action, walk
from motionsynth.data.synthetic.body import Subject, body_positions, make_subjects, place_in_world
from motionsynth.formats.npz import read_npz, write_npz
from motionsynth.formats.ptd import INCH, bml_file_name, format_ptd

FPS = 60.0
ACTIONS = ("walk", "knock", "lift", "throw")
MARKER_FILE = "synthetic.json"
NOISE_M = 0.002  # marker noise, standard deviation per coordinate
DROPOUT_CHANCE = 0.35  # chance that a recording has dropped markers
DIFFICULTIES = ("hard", "easy")


@dataclass(frozen=True)
class SyntheticSpec:
    """What to generate. ``walks`` long walks and ``repetitions`` of each arm action per affect."""

    subjects: int = 30
    seed: int = 0
    repetitions: int = 10
    walks: int = 2
    walk_seconds: float = 22.0
    actions: tuple[str, ...] = ACTIONS
    affects: tuple[str, ...] = tuple(AFFECTS)
    difficulty: str = "hard"  # "easy": the first library (one way per action, no idling)

    def __post_init__(self) -> None:
        if self.difficulty not in DIFFICULTIES:
            raise ConfigError(f"unknown synthetic difficulty {self.difficulty!r}; valid: {', '.join(DIFFICULTIES)}")
        if self.subjects < 1 or self.repetitions < 1 or self.walks < 0 or self.walk_seconds < 5:
            raise ConfigError(
                "synthetic library needs subjects >= 1, repetitions >= 1, walks >= 0 and walk_seconds >= 5"
            )
        for kind, values, valid in (("action", self.actions, ACTIONS), ("affect", self.affects, tuple(AFFECTS))):
            unknown = [v for v in values if v not in valid]
            if unknown or not values:
                raise ConfigError(
                    f"unknown synthetic {kind} {', '.join(unknown) or '(none)'}; valid: {', '.join(valid)}"
                )

    def key(self) -> str:
        """Hash of the parameters, the package version and the generator's own source code, so a
        cached library is never reused after the code that made it changes."""
        from motionsynth import __version__

        text = json.dumps({"spec": asdict(self), "version": __version__, "code": _code_hash()}, sort_keys=True)
        return hashlib.sha256(text.encode()).hexdigest()[:16]


@functools.cache
def _code_hash() -> str:
    digest = hashlib.sha256()
    for path in sorted(Path(__file__).parent.glob("*.py")):
        digest.update(path.read_bytes())
    return digest.hexdigest()[:16]


def parse_spec(text: str) -> SyntheticSpec:
    """``"subjects=30,seed=0"`` -> SyntheticSpec; lists use ``+`` (``actions=walk+knock``)."""
    valid = {f.name: f for f in fields(SyntheticSpec)}
    values: dict = {}
    for item in filter(None, (p.strip() for p in text.split(","))):
        name, _, raw = item.partition("=")
        name = name.strip()
        if name not in valid or not raw:
            raise ConfigError(
                f"bad synthetic option {item!r}; valid keys: {', '.join(valid)} (e.g. synthetic:subjects=30,seed=0)"
            )
        try:
            if name in ("actions", "affects"):
                values[name] = tuple(v for v in raw.split("+") if v)
            elif name == "walk_seconds":
                values[name] = float(raw)
            elif name == "difficulty":
                values[name] = raw
            else:
                values[name] = int(raw)
        except ValueError:
            raise ConfigError(f"synthetic option {name} must be a number, got {raw!r}") from None
    return SyntheticSpec(**values)


def recordings(spec: SyntheticSpec, only_subject: int | None = None) -> Iterator[tuple[int, Subject, str, str, int]]:
    """(subject index, subject, action, affect, repetition) for every recording, in file order."""
    for s, subject in enumerate(make_subjects(spec.subjects, spec.seed, spec.difficulty)):
        if only_subject is not None and s != only_subject:
            continue
        for action in spec.actions:
            for affect in spec.affects:
                for repetition in range(1, (spec.walks if action == "walk" else spec.repetitions) + 1):
                    yield s, subject, action, affect, repetition


def count_recordings(spec: SyntheticSpec) -> int:
    per_affect = sum(spec.walks if a == "walk" else spec.repetitions for a in spec.actions)
    return spec.subjects * len(spec.affects) * per_affect


def make_recording(
    spec: SyntheticSpec, index: int, subject: Subject, action: str, affect: str, repetition: int
) -> Motion:
    """One recording as the library would hold it: 60 Hz, noisy markers, filled gaps."""
    rng = np.random.default_rng([spec.seed, index, ACTIONS.index(action), tuple(AFFECTS).index(affect), repetition])
    style = AFFECTS[affect]
    hard = spec.difficulty == "hard"
    if action == "walk":
        seconds = rng.uniform(0.9, 1.1) * spec.walk_seconds
        if hard:
            intensity = variants.affect_intensity(subject, rng)
            style = variants.intensity(style, intensity)
        pose, heading = walk(subject, style, rng, seconds, FPS)
        variant = {"affect_intensity": round(intensity, 3)} if hard else {}
    elif hard:
        pose, heading, variant = variants.arm_action(action, subject, style, rng, FPS)
    else:
        pose, heading = arm_action(action, subject, style, rng, FPS)
        variant = {}
    world = place_in_world(subject, body_positions(subject, pose), heading, rng.uniform(-1.5, 1.5, size=2))
    noise = uniform_filter1d(rng.normal(0.0, NOISE_M * np.sqrt(3.0), world.shape), size=3, axis=0)
    positions = world + noise
    gaps = _dropouts(rng, positions.shape[0])
    positions[gaps] = 0.0
    positions = _printed_precision(positions)
    return Motion(
        positions=fill_gaps(positions, gaps),
        fps=FPS,
        skeleton=BML15,
        labels={"action": action, "affect": affect},
        subject=subject.id,
        source="synthetic",
        gaps=gaps,
        metadata={
            "repetition": repetition,
            "synthetic": True,
            "spec": spec.key(),
            "handedness": subject.handedness,
            "stature": round(subject.stature, 4),
            "difficulty": spec.difficulty,
            **({"variant": variant} if variant else {}),
        },
    )


def _dropouts(rng: np.random.Generator, frames: int) -> np.ndarray:
    gaps = np.zeros((frames, BML15.num_joints), dtype=bool)
    if rng.random() < DROPOUT_CHANCE:
        for _ in range(int(rng.integers(1, 4))):
            start, length = int(rng.integers(1, frames - 13)), int(rng.integers(1, 13))
            gaps[start : start + length, int(rng.integers(BML15.num_joints))] = True
    return gaps


def _printed_precision(positions: np.ndarray) -> np.ndarray:
    """Round to what a PTD file holds (6 significant digits in inches), so that the in-memory
    library and a PTD tree read back agree exactly."""
    inches = positions / INCH
    magnitude = np.floor(np.log10(np.maximum(np.abs(inches), 1e-300)))
    scale = 10.0 ** (5 - magnitude)
    return np.where(inches == 0, 0.0, np.round(inches * scale) / scale) * INCH


def _subject_motions(spec: SyntheticSpec, subject: int) -> list[Motion]:
    return [make_recording(spec, *item) for item in recordings(spec, subject)]


def _write_subject(spec: SyntheticSpec, subject: int, folder: Path) -> int:
    count = 0
    for motion in _subject_motions(spec, subject):
        subject_dir = folder / f"{motion.subject}_pt"
        subject_dir.mkdir(exist_ok=True)
        name = bml_file_name(
            motion.subject, motion.labels["action"], motion.labels["affect"], motion.metadata["repetition"]
        )
        write_bytes_atomic(subject_dir / name, format_ptd(motion))
        count += 1
    return count


def _start_method() -> str:
    """fork where it is safe, else spawn. Spawn re-runs the caller's script in every worker, so a
    script without ``if __name__ == "__main__":`` fails; fork cannot once torch has started its
    thread pools (a forked child can deadlock on them), so it is used only while torch is not
    imported (a script that reads the library first, as the examples do)."""
    return "fork" if "fork" in multiprocessing.get_all_start_methods() and "torch" not in sys.modules else "spawn"


def _per_subject(work, spec: SyntheticSpec, extra: tuple, progress: bool, workers: int | None) -> Iterator:
    """Run ``work(spec, subject, *extra)`` for every subject, in order, on up to ``workers``
    processes (default: the machine's cores); a progress bar counts subjects."""
    workers = max(1, min(workers or os.cpu_count() or 1, spec.subjects))
    bar = Bar(spec.subjects, "synthesising", "subject", progress)
    try:
        if workers == 1:
            for subject in range(spec.subjects):
                yield work(spec, subject, *extra)
                bar.update()
            return
        with ProcessPoolExecutor(workers, mp_context=multiprocessing.get_context(_start_method())) as pool:
            futures = [pool.submit(work, spec, subject, *extra) for subject in range(spec.subjects)]
            for future in futures:
                yield future.result()
                bar.update()
    finally:
        bar.close()


def generate(spec: SyntheticSpec, progress: bool = True, workers: int | None = None) -> Iterator[Motion]:
    """Every recording of the library, subject by subject (bounded memory with ``workers=1``)."""
    for motions in _per_subject(_subject_motions, spec, (), progress, workers):
        yield from motions


def cache_dir() -> Path:
    """``$MOTIONSYNTH_CACHE``, else ``$XDG_CACHE_HOME/motionsynth``, else ``~/.cache/motionsynth``."""
    if os.environ.get("MOTIONSYNTH_CACHE"):
        return Path(os.environ["MOTIONSYNTH_CACHE"])
    base = Path(os.environ.get("XDG_CACHE_HOME") or Path.home() / ".cache")
    return base / "motionsynth"


def load_synthetic(
    spec: SyntheticSpec = SyntheticSpec(), *, cache: bool = True, progress: bool = True, workers: int | None = None
) -> list[Motion]:
    """The whole library in memory, cached in :func:`cache_dir` under its parameters' hash."""
    path = cache_dir() / f"synthetic-{spec.key()}.npz"
    if cache and path.is_file():
        return read_npz(path)
    motions = list(generate(spec, progress, workers))
    if cache:
        path.parent.mkdir(parents=True, exist_ok=True)
        write_npz(motions, path)
    return motions


def load_synthetic_spec(text: str, progress: bool = True) -> list[Motion]:
    return load_synthetic(parse_spec(text), progress=progress)


def write_synthetic_tree(
    spec: SyntheticSpec, out: str | Path, *, overwrite: bool = False, progress: bool = True, workers: int | None = None
) -> int:
    """Write the library as ``<out>/<subj>_pt/<subj>_<action>_<affect>_<rep>_fin.ptd`` files,
    with a ``synthetic.json`` marker at the top. Returns the number of files written."""
    with atomic_directory(Path(out), overwrite=overwrite) as folder:
        marker = {"synthetic": True, "generator": "motionsynth", "spec": asdict(spec), "key": spec.key(),
                  "note": "SYNTHETIC motions made by motionsynth's procedural generator; not motion capture."}  # fmt: skip
        (folder / MARKER_FILE).write_text(json.dumps(marker, indent=2))
        count = sum(_per_subject(_write_subject, spec, (folder,), progress, workers))
    return count


def synthetic_marker(root: Path) -> dict | None:
    """The marker of a tree written by :func:`write_synthetic_tree`, or None."""
    path = Path(root) / MARKER_FILE
    if not path.is_file():
        return None
    try:
        return json.loads(path.read_text())
    except ValueError:
        return None
