"""``motionsynth compare``: the scoreboard that decides every model change.

Every model of a preset trains on the same prepared data with the same budget, then all are
measured on the same held-out subjects with one recognition evaluator trained once on real
data. Stages, each resumable (a finished stage is read back, not redone):

1. data: the built-in synthetic library or ``--data``, prepared with whole subjects held out;
2. models: one run per model (per model and training seed with ``seeds``) under
   ``DIR/models/<name>/`` (``done.json`` when finished);
3. evaluator: the recognition CNN (evaluation/recogniser.py), cached by data hash;
4. scores: per model ``DIR/models/<name>/scores.json`` (short-horizon set statistics and 30 s
   rollout measures, per action);
5. ``DIR/scoreboard.json``, ``DIR/scoreboard.md`` and pose strips of 30 s rollouts, real on top.
"""

from __future__ import annotations

import json
import re
import sys
import time
from dataclasses import asdict, dataclass, field, fields, replace
from importlib import resources
from pathlib import Path

import numpy as np

from motionsynth.core.atomic import write_bytes_atomic
from motionsynth.core.errors import ConfigError, DataError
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
from motionsynth.evaluation import quality
from motionsynth.evaluation.classify import ClassifierConfig
from motionsynth.evaluation.recogniser import Evaluator, evaluator_of, flat
from motionsynth.evaluation.scoreboard import (
    action_index,
    classification_accuracy_score,
    real_reference,
    real_trained,
    rollout_measures,
    rollout_positions,
    rollout_seeds,
)
from motionsynth.generation import Synthesizer
from motionsynth.training.checkpoint import checkpoints, load_checkpoint
from motionsynth.training.config import Config, framing
from motionsynth.training.run import resume, train

if sys.version_info >= (3, 11):
    import tomllib
else:  # pragma: no cover - Python 3.10
    import tomli as tomllib

SCHEMA = 1
STATISTICS = (
    "FID: random halves A/B of the held-out real clips; floor = FID(A, B), model = FID(clips generated from A's seeds, B), "
    "both N/2 vs N/2; diversity and multimodality from pairs drawn without replacement; mean and 1.96 std / sqrt(n) over "
    "the repetitions (new splits and pairs, one generated set); a recognition evaluator trained once on the real training "
    "split (cached by data hash) for every model; the classification accuracy score: the mean accuracy of "
    "preset.cas_classifiers classifiers (seeds 0, 1, ...) trained on generated clips over the mean of as many trained on "
    "the real training clips (cached), per action the same with mean recalls"
)


@dataclass(frozen=True)
class ComparePreset:
    name: str
    subjects: int
    test_fraction: float
    budget_seconds: float
    repetitions: int
    rollout_seconds: float
    rollout_samples: int
    classifier: ClassifierConfig
    models: dict[str, tuple[str, tuple[str, ...]]] = field(default_factory=dict)
    windows_per_group: int = 0  # 0: every window
    cas_classifiers: int = 1  # classifiers per side of the classification accuracy score, seeds 0, 1, ...


def presets() -> dict[str, ComparePreset]:
    """The presets of ``configs/compare.toml``."""
    raw = tomllib.loads(resources.files("motionsynth.configs").joinpath("compare.toml").read_text())
    out = {}
    for name, table in raw.items():
        table = dict(table)
        try:
            models = {k: (v["config"], tuple(v.get("set", ()))) for k, v in table.pop("models").items()}
            classifier = ClassifierConfig(**table.pop("classifier"))
            out[name] = ComparePreset(name=name, classifier=classifier, models=models, **table)
            if out[name].cas_classifiers < 1:
                raise TypeError(f"cas_classifiers must be at least 1, got {out[name].cas_classifiers}")
        except (KeyError, TypeError) as error:
            known = ", ".join(f.name for f in fields(ComparePreset))
            raise ConfigError(f"configs/compare.toml [{name}]: {error} (keys: {known})") from None
    return out


class Stages:
    """Where a comparison writes, and how it talks."""

    def __init__(self, out: Path, preset: ComparePreset, progress: bool) -> None:
        self.out, self.preset, self.progress = out, preset, progress
        self.started = time.time()

    def say(self, text: str) -> None:
        if self.progress:
            print(f"[{time.time() - self.started:6.0f} s] {text}", flush=True)


def compare(
    out: str | Path,
    *,
    preset: str = "quick",
    data: str | Path | None = None,
    models: list[str] | None = None,
    overrides: list[str] = (),
    variants: list[str] = (),
    pattern: str | None = None,
    read_options: dict | None = None,
    window_modes: tuple[str, ...] = (),
    window: int | None = None,
    seed_frames: int | None = None,
    pad: str = "none",
    seeds: list[int] | None = None,
    progress: bool = True,
) -> dict:
    """Train, measure and rank the preset's models; returns scoreboard.json's content.
    ``pattern`` and ``read_options``: how ``data`` files are read (data/library.py::scan_motions);
    ``window_modes``, ``window`` (default 125) and ``pad``: how they become windows (as ``data
    prepare``); ``seed_frames`` (default 25): the models' seed and chunk length. ``variants``:
    ``NAME=MODEL`` items, each one more model trained and measured in the same run, a copy of
    the preset's MODEL that ``overrides`` (``NAME:key=value``) can change (another setting or
    another training seed, side by side with the original). ``seeds``: train every chosen model
    once per training seed instead (runs ``MODEL-seedS``), and add each model's mean and range
    over the seeds, and the goals each run misses, to the scoreboard (``seeds``).

    Example (the smoke preset: tiny models, a minute on a CPU; "quick" is the real scoreboard):
        >>> import tempfile, motionsynth
        >>> board = motionsynth.compare(f"{tempfile.mkdtemp()}/board", preset="smoke", progress=False)
        >>> list(board["models"]), sorted(board["models"]["improved"]["rollouts"])
        (['paper', 'improved', 'lstm'], ['knock', 'lift', 'throw', 'walk'])
    """
    table = presets()
    if preset not in table:
        raise ConfigError(f"unknown compare preset {preset!r}; valid: {', '.join(table)}")
    p, added = _with_variants(table[preset], variants)
    chosen = [*(m for m in (models or table[preset].models) if m not in added), *added]
    unknown = [m for m in chosen if m not in p.models]
    if unknown:
        raise ConfigError(f"unknown model {unknown[0]!r} for preset {preset}; valid: {', '.join(p.models)}")
    extra = _model_overrides(overrides, p)
    p, chosen, extra, groups = _with_seeds(p, chosen, extra, seeds)
    if data is not None and not Path(data).exists():
        raise DataError(f"--data {data} does not exist (expected a prepared folder, a motion library folder or file)")
    options = _prepare_options(p, data, window_modes, window, pad)
    framed = framing(options.window, 25 if seed_frames is None else seed_frames)
    configs = {
        m: Config.from_toml(p.models[m][0], [*p.models[m][1], *framed, *_budget(p), *extra.get(m, [])]) for m in chosen
    }
    out = Path(out)
    motions = None  # read before anything is written, so that unreadable data leave nothing behind
    if data is not None and not (Path(data) / "manifest.json").is_file() and not (out / "prepared").is_dir():
        motions = _motions(data, progress, pattern, read_options)
    out.mkdir(parents=True, exist_ok=True)
    stages = Stages(out, p, progress)
    source = str(Path(data).resolve()) if data else f"synthetic:subjects={p.subjects},seed=0"
    settings = {"preset": preset, "source": source, "overrides": sorted(overrides)}
    if variants:
        settings["variants"] = sorted(variants)
    if seeds:
        settings["seeds"] = list(seeds)
    if pattern or read_options:
        settings.update(pattern=pattern, read_options=dict(read_options or {}))
    framing_given = {"window_modes": list(window_modes), "window": window, "seed_frames": seed_frames,
                     "pad": None if pad == "none" else pad}  # fmt: skip
    settings.update({k: v for k, v in framing_given.items() if v})  # older folders: none of them
    _check_settings(out, settings)
    stages.say(f"[1/5] data ({source})")
    prepared_path = _data(stages, data, source, options, motions)
    prepared = load_prepared(prepared_path)
    test, train_index = prepared.select("test"), prepared.select("train")
    if test.size == 0 or train_index.size == 0:
        raise DataError("compare needs held-out subjects and training subjects; the prepared data lack one of them")
    runs = {}
    for i, name in enumerate(chosen):
        stages.say(f"[2/5] model {i + 1}/{len(chosen)}: {name} ({_budget_text(configs[name])})")
        runs[name] = _train(stages, name, configs[name], prepared_path)
    stages.say("[3/5] recognition evaluator (trained once on real data, cached)")
    from motionsynth.data.synthetic.library import cache_dir

    prior = configs[chosen[0]].model.prior
    evaluator = evaluator_of(prepared, train_index, test, "action", prior, p.classifier, cache_dir())
    stages.say(f"      evaluator accuracy on held-out real clips: {evaluator.accuracy:.3f}")
    real = real_reference(prepared, test, prior, configs[chosen[0]].model.future)
    stages.say(f"      {p.cas_classifiers} real-trained classifiers for the classification accuracy score (cached)")
    reference = _cas_reference(prepared, train_index, test, prior, evaluator, p, cache_dir())
    scores = {}
    for i, name in enumerate(chosen):
        stages.say(f"[4/5] measuring {i + 1}/{len(chosen)}: {name}")
        scores[name] = _scores(stages, name, runs[name], prepared, evaluator, real, reference)
    stages.say("[5/5] scoreboard and pictures")
    board = {
        "schema": SCHEMA,
        "preset": asdict(p),
        "data": {"source": source, "synthetic": data is None, "windows": int(len(prepared.windows)),
                 "train_windows": int(train_index.size), "test_windows": int(test.size),
                 "test_subjects": sorted(set(prepared.subjects[test].tolist()))},
        "statistics": STATISTICS,
        "evaluator": {"accuracy_on_held_out_real": evaluator.accuracy, "recall": evaluator.recall,
                      "classifier": asdict(p.classifier), "cache_key": evaluator.key},
        "cas_reference": reference,
        "real": real,
        "models": scores,
        "runs": {name: str(Path(run).relative_to(out)) for name, run in runs.items()},
    }  # fmt: skip
    if groups:
        from motionsynth.workflows.scoreboard_report import over_seeds

        board["seeds"] = {"seeds": list(seeds), "models": over_seeds(scores, groups)}
    shown = {names[0]: runs[names[0]] for names in groups.values()} if groups else runs  # a model's first seed
    board["pictures"] = _pictures(stages, shown, prepared, test)
    write_bytes_atomic(out / "scoreboard.json", json.dumps(board, indent=1).encode())
    from motionsynth.workflows.scoreboard_report import write_markdown

    write_markdown(out / "scoreboard.md", board)
    stages.say(f"wrote {out / 'scoreboard.md'}, {out / 'scoreboard.json'}")
    return board


def _with_variants(p: ComparePreset, items) -> tuple[ComparePreset, list[str]]:
    """The preset with ``NAME=MODEL`` variants (--variant) added as models, and their names."""
    models, added = dict(p.models), []
    for item in items:
        name, sep, base = (part.strip() for part in item.partition("="))
        if not sep or base not in p.models or not re.fullmatch(r"[A-Za-z0-9][A-Za-z0-9_.-]*", name):
            raise ConfigError(
                f"--variant expects NAME=MODEL with MODEL one of {', '.join(p.models)} and NAME of letters, digits, "
                f"'.', '_' or '-', got {item!r}"
            )
        if name in models:
            raise ConfigError(f"--variant {item!r}: a model named {name!r} is already compared")
        models[name] = p.models[base]
        added.append(name)
    return replace(p, models=models), added


def _with_seeds(p: ComparePreset, chosen: list[str], extra: dict[str, list[str]], seeds):
    """``seeds`` (--seeds): each chosen model becomes one run per training seed, ``MODEL-seedS``
    with the model's own settings and ``train.seed=S``; returns the preset, the runs, their
    settings and, per model, its runs ({} without seeds)."""
    if not seeds:
        return p, chosen, extra, {}
    if len(set(seeds)) != len(seeds) or any(not isinstance(s, int) or s < 0 for s in seeds):
        raise ConfigError(f"--seeds expects distinct training seeds, whole numbers from 0, got {list(seeds)}")
    models, settings, groups = dict(p.models), dict(extra), {}
    for m in chosen:
        if any(item.split("=")[0].strip() == "train.seed" for item in extra.get(m, [])):
            raise ConfigError(f"--seeds sets every run's train.seed; drop --set {m}:train.seed")
        groups[m] = [f"{m}-seed{s}" for s in seeds]
        for name, s in zip(groups[m], seeds):
            if name in models:
                raise ConfigError(f"--seeds: a model named {name!r} is already compared")
            models[name] = p.models[m]
            settings[name] = [*extra.get(m, []), f"train.seed={s}"]
    return replace(p, models=models), [n for m in chosen for n in groups[m]], settings, groups


def _model_overrides(items, p: ComparePreset) -> dict[str, list[str]]:
    """``MODEL:key=value`` items by model name (--set)."""
    out: dict[str, list[str]] = {}
    for item in items:
        model, sep, setting = item.partition(":")
        if not sep or model not in p.models or "=" not in setting:
            raise ConfigError(f"--set expects MODEL:key=value with MODEL one of {', '.join(p.models)}, got {item!r}")
        out.setdefault(model, []).append(setting)
    return out


def _budget(p: ComparePreset) -> list[str]:
    return [f"train.max_seconds={p.budget_seconds}"] if p.budget_seconds else []


def _budget_text(config: Config) -> str:
    t = config.train
    if t.max_seconds:
        return f"{t.max_seconds:g} s of training, at most {t.iterations} iterations"
    return f"{t.iterations} iterations"


def _check_settings(out: Path, settings: dict) -> None:
    path = out / "compare.json"
    if path.is_file():
        old = json.loads(path.read_text())
        if old != settings:
            raise ConfigError(f"{out} holds a comparison made with other settings ({old}); use another --out folder")
    else:
        write_bytes_atomic(path, json.dumps(settings).encode())


def _motions(data, progress: bool, pattern: str | None = None, read_options: dict | None = None) -> list:
    from motionsynth.data.library import scan_motions

    motions = scan_motions(data, pattern=pattern, read_options=read_options, progress=progress)[0]
    if not motions:
        raise DataError(f"--data {data}: no motions could be read from it")
    return motions


def _prepare_options(p: ComparePreset, data, window_modes, window: int | None, pad: str) -> PrepareOptions:
    """How compare prepares motions; with an already prepared ``data`` folder, its windows (and
    window options that would change them are refused)."""
    if data is not None and (Path(data) / "manifest.json").is_file():
        have = int(json.loads((Path(data) / "manifest.json").read_text())["options"]["window"])
        if (window is not None and window != have) or window_modes or pad != "none":
            raise ConfigError(f"--data {data} is prepared already ({have}-frame windows); --window, --window-mode "
                              "and --pad apply only to data compare prepares itself")  # fmt: skip
        window = have
    modes = parse_window_modes(window_modes)
    return PrepareOptions(
        test_fraction=p.test_fraction,
        seed=0,
        window=PrepareOptions.window if window is None else window,
        pad=pad,
        **modes,
    )


def _data(stages: Stages, data, source: str, options: PrepareOptions, motions: list | None = None) -> Path:
    """The prepared folder every model trains on: ``--data`` itself when it is one, else the
    motions (``--data``: any library, file or folder ``load_many`` reads) prepared once into
    ``DIR/prepared``."""
    path = stages.out / "prepared"
    if (path / "manifest.json").is_file():
        return path
    p = stages.preset
    if data is not None and (Path(data) / "manifest.json").is_file():
        return Path(data)
    if data is None:
        from motionsynth.data.synthetic import SyntheticSpec, load_synthetic

        motions = load_synthetic(SyntheticSpec(subjects=p.subjects), progress=stages.progress)
    elif motions is None:
        motions = _motions(data, stages.progress)
    prepared = prepare(motions, options, source=source, progress=stages.progress)
    if p.windows_per_group:
        prepared = subset(
            prepared, cap_per_group(prepared, p.windows_per_group), prepared.select("test"), source=source
        )
    return save_prepared(prepared, path, overwrite=True)


def _train(stages: Stages, name: str, config: Config, data: Path) -> Path:
    """The model's run: read back when finished, resumed when started, else trained."""
    folder = stages.out / "models" / name
    done = folder / "done.json"
    if done.is_file():
        return stages.out / json.loads(done.read_text())["run"]
    folder.mkdir(parents=True, exist_ok=True)
    runs = sorted(r for r in (folder / "runs").glob("*") if checkpoints(r)) if (folder / "runs").is_dir() else []
    if runs:
        stages.say(f"      resuming {runs[-1].name}")
        run = resume(runs[-1], progress=stages.progress, alone=True)
    else:
        run = train(config, data, folder / "runs", progress=stages.progress, alone=True)
    payload = load_checkpoint(checkpoints(run)[-1])
    step, seconds = int(payload["step"]), float(payload["trainer"].get("elapsed", 0.0))
    stages.say(f"      {name}: {step} iterations in {seconds:.0f} s")
    write_bytes_atomic(
        done, json.dumps({"run": str(run.relative_to(stages.out)), "iterations": step, "seconds": seconds}).encode()
    )
    return run


def _cas_reference(prepared, train_index, test, prior, evaluator: Evaluator, p: ComparePreset, cache: Path) -> dict:
    """The classification accuracy score's real-trained side (scoreboard.real_trained), kept
    beside the evaluator in the cache under its key (which digests the data, the split and the
    classifier) and the number of classifiers."""
    path = cache / f"cas-reference-{evaluator.key}-{p.cas_classifiers}.json"
    if path.is_file():
        try:
            return json.loads(path.read_text())
        except (OSError, ValueError):
            pass  # unreadable: train again and overwrite

    def real(index):
        return flat(prepared.windows[index, prior:]), evaluator.labels(prepared.labels["action"][index])

    reference = real_trained(*real(train_index), *real(test), evaluator.classes, p.classifier, p.cas_classifiers)
    cache.mkdir(parents=True, exist_ok=True)
    write_bytes_atomic(path, json.dumps(reference, indent=1).encode())
    return reference


def _scores(
    stages: Stages, name: str, run: Path, prepared: PreparedData, evaluator: Evaluator, real: dict, reference: dict
) -> dict:
    path = stages.out / "models" / name / "scores.json"
    if path.is_file():
        return json.loads(path.read_text())
    from motionsynth.generation import generate_for_windows

    p = stages.preset
    synthesizer = Synthesizer.from_run(run)
    prior = synthesizer.config.model.prior
    test, train_index = prepared.select("test"), prepared.select("train")
    started = time.time()
    generated = flat(generate_for_windows(synthesizer, prepared, test))  # (N, W - P, C)
    real_clips = flat(prepared.windows[test, prior:])
    g_features, g_predicted = evaluator.features(generated)
    r_features, _ = evaluator.features(real_clips)
    y = evaluator.labels(prepared.labels["action"][test])
    statistics = quality.set_statistics(
        lambda rep: (g_features, g_predicted), r_features, y, evaluator.classes, p.repetitions
    )
    stages.say(f"      classification accuracy score ({p.cas_classifiers} classifiers trained on generated clips only)")
    cas = classification_accuracy_score(
        synthesizer, prepared, train_index, real_clips, y, evaluator, p.classifier, reference
    )
    stages.say(f"      {p.rollout_seconds:g} s rollouts, {p.rollout_samples} per action")
    rollouts = {
        action: rollout_measures(synthesizer, prepared, index, p.rollout_seconds, p.rollout_samples, real[action])
        for action, index in action_index(prepared, test).items()
    }
    done = json.loads((stages.out / "models" / name / "done.json").read_text())
    scores = {
        "model": synthesizer.config.model.kind,
        "algorithm": synthesizer.config.train.algorithm if synthesizer.config.model.kind != "lstm" else "mse",
        "config": synthesizer.config.name,
        "iterations": done["iterations"],
        "training_seconds": done["seconds"],
        "parameters": int(sum(t.numel() for t in synthesizer.generator.parameters())),
        "short_horizon": statistics,
        "classification_accuracy_score": cas,
        "rollouts": rollouts,
        "measure_seconds": time.time() - started,
    }
    write_bytes_atomic(path, json.dumps(scores, indent=1).encode())
    return scores


def _pictures(stages: Stages, runs: dict, prepared: PreparedData, test: np.ndarray) -> dict:
    """Per action: a held-out real window on top, then each model's first rollout."""
    try:
        from motionsynth.viz.render import pose_strip
    except ImportError:
        return {"note": "install motionsynth[viz] for pose strips"}
    from motionsynth.core.motion import Motion

    p = stages.preset
    synthesizers = {name: Synthesizer.from_run(run) for name, run in runs.items()}
    written = {}
    for action, index in action_index(prepared, test).items():
        seed = rollout_seeds(index, p.rollout_samples)[:1]
        fps = float(prepared.fps[seed[0]])
        motions = [Motion(prepared.windows[seed[0]], fps, prepared.skeleton, labels={"action": action}, source="real")]
        titles = [f"real, held-out subject {prepared.subjects[seed[0]]} ({motions[0].duration:.1f} s)"]
        for name, synthesizer in synthesizers.items():
            positions, rate = rollout_positions(synthesizer, prepared, seed, p.rollout_seconds)
            motions.append(Motion(positions[0], rate, prepared.skeleton, labels={"action": action}, source="generated"))
            titles.append(f"{name}: {p.rollout_seconds:g} s from the same seed")
        path = stages.out / f"rollouts-{action}.png"
        pose_strip(motions, path, poses=12, titles=titles)
        written[action] = path.name
    return written
