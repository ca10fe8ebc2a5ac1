"""``motionsynth reproduce``: the paper's evaluation end to end, resumable.

Stages (each keeps its results in ``out`` and is skipped when they are there):
1. data: the library (built-in synthetic, or ``--data PATH``) cut into 125-frame windows;
2. generators: for each protocol (LOSO, stratified k-fold) and each model (Attention WGAN-GP,
   LSTM, ablations), one generator per generator fold, trained without that fold's test
   windows, then one synthetic motion per real window, seeded by its first 25 frames;
3. classifiers: the protocols' CNN classifiers on real, real + generated and generated-only
   training sets (and 10 % / 20 % of the real data for LOSO), trained together, batched;
4. metrics: angle curves and motion metrics against ground truth, the field's standard
   metrics, and 10 s / 30 s rollouts, for each model's first LOSO generator fold;
5. report: ``report.md``, ``report.html`` and ``results.json`` (workflows.report).
"""

from __future__ import annotations

import json
import time
import zlib
from dataclasses import asdict, dataclass, field, replace
from pathlib import Path

import numpy as np

from motionsynth.core.atomic import write_arrays_atomic, write_bytes_atomic
from motionsynth.core.errors import ConfigError, DataError
from motionsynth.data.prepare import (
    PreparedData,
    PrepareOptions,
    cap_per_group,
    load_prepared,
    prepare,
    save_prepared,
    subset,
)
from motionsynth.evaluation import metrics
from motionsynth.evaluation.classify import (
    ClassifierConfig,
    Pool,
    Task,
    class_indices,
    fit_one,
    flat_clips,
    train_batched,
)
from motionsynth.evaluation.protocols import (
    check_leakage,
    f1_per_class,
    kfold,
    loso,
    scarce,
    summarise,
    wilcoxon,
)
from motionsynth.evaluation.standard import standard_metrics
from motionsynth.generation import Synthesizer
from motionsynth.training.checkpoint import checkpoints, load_checkpoint
from motionsynth.training.config import Config
from motionsynth.training.distributed import init_group
from motionsynth.training.distributed import world as distributed_world
from motionsynth.training.run import resume, train

ABLATIONS = {
    "no-attention": (("model.attention=false",), "WGAN-GP without attention"),
    "no-skeleton": (("loss.skeleton=0.0",), "Attention WGAN-GP without skeleton loss"),
    "no-blend": (("loss.blend=0.0",), "Attention WGAN-GP without blend loss"),
}


@dataclass(frozen=True)
class Preset:
    name: str
    subjects: int  # size of the built-in synthetic library (ignored with --data)
    windows_per_group: int | None  # at most this many windows per (subject, action, affect)
    attention: tuple[str, tuple[str, ...]]  # training preset and overrides
    lstm: tuple[str, tuple[str, ...]]
    ablations: tuple[str, ...]
    generator_folds: int
    kfold: int
    classifier: ClassifierConfig
    repetitions: int
    scarcity: tuple[float, ...] = (0.1, 0.2)
    rollout_seconds: tuple[float, ...] = (10.0, 30.0)


# The improved model (docs/improved-model.md) at the smoke preset's sizes.
SMOKE_IMPROVED = (
    "train.iterations=4", "model.hidden=16", "model.latent=32", "model.noise=4", "model.critic_hidden=16",
    "model.classifier_hidden=8", "train.batch_size=8", "train.log_every=1", "train.checkpoint_every=2",
)  # fmt: skip

PRESETS = {
    "smoke": Preset(
        "smoke", 6, 3, ("improved", SMOKE_IMPROVED), ("smoke", ("model.kind='lstm'", "train.lr=0.001")), ("no-attention",),
        3, 3, ClassifierConfig(steps=15, batch_size=16, hidden=16, features=16), 3,
    ),
    "fast": Preset(
        "fast", 30, 10,
        ("improved", ("train.iterations=400", "train.sample_every=100000", "train.checkpoint_every=200")),
        ("lstm", ("train.iterations=400", "model.lstm_hidden=128", "train.batch_size=32", "data.pair_stride=5",
                  "train.sample_every=100000", "train.checkpoint_every=200", "train.log_every=25")),
        (), 5, 10, ClassifierConfig(steps=300, batch_size=32, hidden=32, features=32), 20,
    ),
    "paper": Preset(
        "paper", 30, None, ("paper", ()), ("lstm", ()), tuple(ABLATIONS), 5, 10,
        ClassifierConfig(steps=1500, batch_size=64, hidden=48, features=64), 20,
    ),
}  # fmt: skip


@dataclass
class Context:
    out: Path
    preset: Preset
    label: str
    strict: bool
    progress: bool
    source: str
    timings: dict = field(default_factory=dict)
    rank: int = 0
    world: int = 1

    @property
    def main(self) -> bool:
        return self.rank == 0

    def say(self, text: str) -> None:
        if self.progress and self.main:
            print(text, flush=True)

    def barrier(self) -> None:
        if self.world > 1:
            import torch.distributed as dist

            dist.barrier()

    def mine(self, items: list) -> list:
        """This rank's share of ``items`` (every item, alone)."""
        return items[self.rank :: self.world]


def reproduce(
    out: str | Path,
    *,
    preset: str = "fast",
    data: str | Path | None = None,
    label: str = "action",
    strict: bool = False,
    progress: bool = True,
) -> dict:
    """Run (or continue) every stage into ``out``; returns results.json's content."""
    if preset not in PRESETS:
        raise ConfigError(f"unknown preset {preset!r}; valid: {', '.join(PRESETS)}")
    if label not in ("action", "affect"):
        raise ConfigError(f"--label must be action or affect, got {label!r}")
    if data is not None and not Path(data).is_dir():
        raise DataError(f"--data {data} is not a folder (expected a Body Movement Library folder)")
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    p = PRESETS[preset]
    source = str(Path(data).resolve()) if data else f"synthetic:subjects={p.subjects},seed=0"
    rank, world = distributed_world()
    ctx = Context(out, p, label, strict, progress, source, rank=rank, world=world)
    if world > 1:
        import torch.distributed as dist

        if not dist.is_initialized():
            init_group("gloo")  # barriers only; each run trains alone
    if ctx.main:
        _check_settings(ctx)
    ctx.barrier()
    started = time.time()
    ctx.say(f"[1/5] data ({source})")
    windows = _timed(ctx, "data", _data, ctx, data) if ctx.main else None
    ctx.barrier()
    windows = windows if windows is not None else _data(ctx, data)  # the other ranks read rank 0's
    models = _models(p, label)
    protocols = {
        "loso": loso(windows.subjects, p.generator_folds, 0, strict),
        "kfold": kfold(windows.labels[label], p.kfold, p.generator_folds, 0, strict),
    }
    ctx.say(f"[2/5] generators: {len(models)} models x {sum(len(h) for _, h in protocols.values())} folds"
            + (f", spread over {world} processes" if world > 1 else ""))  # fmt: skip
    jobs = []
    for protocol, (folds, held) in protocols.items():
        check_leakage(folds, held)
        jobs += [(protocol, key, j, hold, config) for key, (_, config) in models.items() for j, hold in enumerate(held)]
    runs, synthetic = {}, {}
    mine = ctx.mine(jobs)
    for protocol, key, j, hold, config in mine:
        folder = out / "generators" / protocol / key / f"fold-{j}"
        run = runs[protocol, key, j] = _timed(ctx, "generators", _generator, ctx, folder, windows, hold, config)
        synthetic[protocol, key, j] = _timed(ctx, "synthesis", _synthesise, folder, run, windows)
    ctx.barrier()
    for protocol, key, j, hold, config in jobs:  # the other ranks' jobs are finished now: read them
        if (protocol, key, j) not in runs:
            folder = out / "generators" / protocol / key / f"fold-{j}"
            runs[protocol, key, j] = _generator(ctx, folder, windows, hold, config)
            synthetic[protocol, key, j] = _synthesise(folder, runs[protocol, key, j], windows)
    ctx.say("[3/5] classifiers")
    classification = {
        protocol: _timed(ctx, "classifiers", _classify, ctx, protocol, folds, windows, synthetic, list(models))
        for protocol, (folds, _) in protocols.items()
    }
    ctx.say("[4/5] metrics and rollouts")
    first = {k: runs["loso", k, 0] for k in models}
    if not ctx.main:
        ctx.barrier()  # rank 0 measures and writes the report
        return {}
    evaluation = _timed(ctx, "metrics", _evaluate_models, ctx, windows, protocols["loso"][1][0], first)
    ctx.say("[5/5] report")
    from motionsynth.workflows.report import write_report

    results = {
        "preset": asdict(p),
        "label": label,
        "strict_generator_folds": strict,
        "data": _describe_data(ctx, windows),
        "models": {k: {"name": name, "config": config.to_dict()} for k, (name, config) in models.items()},
        "generator_folds": {
            protocol: [{"held_out_windows": int(len(h)), "held_out_subjects": sorted(set(windows.subjects[h].tolist()))} for h in held]
            for protocol, (_, held) in protocols.items()
        },
        "classification": classification,
        "evaluation": evaluation,
        "timings_s": {**ctx.timings, "total_this_session": time.time() - started},
    }  # fmt: skip
    write_report(out, results)
    ctx.say(f"report: {out / 'report.md'}, {out / 'report.html'}, {out / 'results.json'}")
    ctx.barrier()
    return results


def _timed(ctx: Context, stage: str, fn, *args):
    t = time.time()
    value = fn(*args)
    ctx.timings[stage] = ctx.timings.get(stage, 0.0) + time.time() - t
    return value


def _check_settings(ctx: Context) -> None:
    """An output folder that holds results must have been made with the same settings; one
    whose first stage never finished (e.g. unreadable --data) takes the new ones."""
    settings = {"preset": ctx.preset.name, "label": ctx.label, "strict": ctx.strict, "source": ctx.source}
    path = ctx.out / "settings.json"
    if path.is_file() and (ctx.out / "data" / "prepared").is_dir():
        before = json.loads(path.read_text())
        if before != settings:
            changed = ", ".join(f"{k} {before.get(k)!r} -> {v!r}" for k, v in settings.items() if before.get(k) != v)
            raise ConfigError(f"{ctx.out} holds a reproduction with other settings ({changed}); use a new --out")
    else:
        write_bytes_atomic(path, json.dumps(settings, indent=2).encode())


def _models(p: Preset, label: str) -> dict:
    """key -> (display name, Config) of every generator the preset evaluates."""
    control = ["action"] if label == "action" else ["action", "affect"]
    extra = (f"data.control={json.dumps(control)}",)
    name, overrides = p.attention
    # Table I keeps the paper's row names; the report's settings say which preset ("improved") it is
    out = {"attention": ("Attention WGAN-GP", Config.from_toml(name, [*overrides, *extra, "name='attention'"]))}
    name, overrides = p.lstm
    out["lstm"] = ("LSTM", Config.from_toml(name, [*overrides, *extra, "name='lstm'"]))
    for ablation in p.ablations:
        more, display = ABLATIONS[ablation]
        name, overrides = p.attention
        out[ablation] = (display, Config.from_toml(name, [*overrides, *more, *extra, f"name='{ablation}'"]))
    return out


# --- stage 1: data -------------------------------------------------------------------------


def _data(ctx: Context, data: str | Path | None) -> PreparedData:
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
    path.parent.mkdir(parents=True, exist_ok=True)
    return load_prepared(save_prepared(capped, path, overwrite=True))


def _describe_data(ctx: Context, data: PreparedData) -> dict:
    synthetic = data.manifest.get("data_source") == "synthetic"
    return {
        "source": ctx.source,
        "synthetic": synthetic,
        "windows": int(len(data.windows)),
        "subjects": sorted(set(data.subjects.tolist())),
        "per_label": {f: dict(zip(*np.unique(v, return_counts=True))) for f, v in data.labels.items()},
        "windows_per_group_cap": ctx.preset.windows_per_group,
        "window_frames": int(data.windows.shape[1]),
    }


# --- stage 2: generators -------------------------------------------------------------------


def _generator(ctx: Context, folder: Path, data: PreparedData, held: np.ndarray, config: Config) -> Path:
    """A generator trained on every window but ``held``: reused when finished, resumed when not."""
    done = folder / "done.json"
    if done.is_file():
        return Path(json.loads(done.read_text())["run"])
    prepared = folder / "prepared"
    if not (prepared / "manifest.json").is_file():
        folder.mkdir(parents=True, exist_ok=True)
        save_prepared(subset(data, np.arange(len(data.windows)), held), prepared, overwrite=True)
    runs = sorted((folder / "runs").glob("*")) if (folder / "runs").is_dir() else []
    started = [r for r in runs if checkpoints(r)]
    if started:
        ctx.say(f"  resuming {started[-1]}")
        run = resume(started[-1], progress=ctx.progress, alone=True)
    else:
        ctx.say(f"  training {folder.relative_to(ctx.out)} ({config.train.iterations} iterations)")
        run = train(config, prepared, folder / "runs", progress=ctx.progress and ctx.main, alone=True)
    step = int(load_checkpoint(checkpoints(run)[-1])["step"])
    if step < config.train.iterations:
        raise DataError(f"{run} stopped at iteration {step} of {config.train.iterations}")
    write_bytes_atomic(done, json.dumps({"run": str(run), "step": step, "rank": ctx.rank}).encode())
    return run


def generate_for_windows(synthesizer: Synthesizer, data: PreparedData, index: np.ndarray, seed: int = 0) -> np.ndarray:
    """(len(index), W - P, J, 3) metres: each window's continuation of its first P frames,
    conditioned on that window's labels."""
    c = synthesizer.config.model
    steps = -(-(data.windows.shape[1] - c.prior) // c.future)
    spec = synthesizer.spec
    pieces = []
    for start in range(0, len(index), 1024):
        idx = index[start : start + 1024]
        seeds = synthesizer.normaliser.transform(data.windows[idx, : c.prior]).reshape(len(idx), c.prior, -1)
        control = np.stack([spec.encode({f: str(data.labels[f][i]) for f in spec.fields}) for i in idx])
        generated = synthesizer.continue_normalised(seeds, control, steps, seed=seed + start)
        frames = data.windows.shape[1] - c.prior
        pieces.append(synthesizer.normaliser.inverse(generated[:, :frames]).reshape(len(idx), frames, -1, 3))
    return np.concatenate(pieces).astype(np.float32)


def _synthesise(folder: Path, run: Path, data: PreparedData) -> np.ndarray:
    path = folder / "synthetic.npz"
    if path.is_file():
        with np.load(path, allow_pickle=False) as archive:
            return archive["clips"]
    clips = generate_for_windows(Synthesizer.from_run(run), data, np.arange(len(data.windows)))
    write_arrays_atomic(path, clips=clips)
    return clips


# --- stage 3: classifiers ------------------------------------------------------------------


def set_name(key: str | None, mix: str, fraction: float) -> str:
    """E.g. "real", "real+attention", "attention only", "real@10%"."""
    base = "real" if key is None else (f"real+{key}" if mix == "real+" else f"{key} only")
    return base if fraction >= 1.0 else f"{base}@{round(fraction * 100)}%"


def _classify(ctx: Context, protocol: str, folds, data: PreparedData, synthetic: dict, keys: list[str]) -> dict:
    path = ctx.out / "classify" / f"{protocol}.json"
    if path.is_file():
        return json.loads(path.read_text())
    p = ctx.preset
    classes, y = class_indices(data.labels[ctx.label])
    n = len(data.windows)
    prior = data.windows.shape[1] - synthetic[protocol, keys[0], 0].shape[1]
    clips = [flat_clips(data.windows[:, prior:])]
    offset = {}
    for key in keys:
        for j in range(max(f.generator for f in folds) + 1):
            offset[key, j] = n * len(clips)
            clips.append(flat_clips(synthetic[protocol, key, j]))
    pool = Pool(np.concatenate(clips), np.tile(y, len(clips)), classes)
    del clips
    fractions = (1.0, *p.scarcity) if protocol == "loso" else (1.0,)
    tasks, meta = [], []
    for fold in folds:
        for fraction in fractions:
            train = scarce(fold.train, y, fraction, seed=1000 * fold.index + round(fraction * 100))
            sets = [(None, "", train)]
            for key in keys:
                synth = train + offset[key, fold.generator]
                sets.append((key, "real+", np.concatenate([train, synth])))
                if fraction >= 1.0:
                    sets.append((key, "only", synth))
            for key, mix, index in sets:
                name = set_name(key, mix, fraction)
                tasks.append(
                    Task(
                        f"{protocol}/{name}/{fold.name}", index, fold.test, zlib.crc32(f"{name}/{fold.index}".encode())
                    )
                )
                meta.append((name, fold, fraction))
    ctx.say(f"  {protocol}: {len(tasks)} classifiers ({len(folds)} folds), {p.classifier.steps} steps each, batched")
    predictions = _train_spread(ctx, protocol, pool, tasks)
    sets: dict = {}
    for (name, fold, fraction), predicted in zip(meta, predictions, strict=True):
        f1 = f1_per_class(y[fold.test], predicted, len(classes))
        entry = sets.setdefault(name, {"fraction": fraction, "folds": [], "per_fold_f1": [], "macro_f1": []})
        entry["folds"].append(fold.name)
        entry["per_fold_f1"].append(f1.tolist())
        entry["macro_f1"].append(float(f1.mean()))
    for entry in sets.values():
        entry["summary"] = summarise(entry["per_fold_f1"])
        entry["f1_by_class"] = {
            c: {"mean": m, "std": s}
            for c, m, s in zip(classes, entry["summary"]["mean"], entry["summary"]["std"], strict=True)
        }
    tests = {}
    for fraction in fractions:
        for key in keys:
            a, b = set_name(None, "", fraction), set_name(key, "real+", fraction)
            tests[f"{b} vs {a}"] = wilcoxon(sets[a]["macro_f1"], sets[b]["macro_f1"])
    if "lstm" in keys and "attention" in keys:
        tests["attention only vs lstm only"] = wilcoxon(
            sets["lstm only"]["macro_f1"], sets["attention only"]["macro_f1"]
        )
    result = {
        "protocol": protocol,
        "label": ctx.label,
        "classes": classes,
        "folds": [{"name": f.name, "test_windows": int(len(f.test)), "generator_fold": f.generator} for f in folds],
        "sets": sets,
        "wilcoxon": tests,
        "classifier": asdict(p.classifier),
    }  # fmt: skip
    if ctx.main:
        path.parent.mkdir(parents=True, exist_ok=True)
        write_bytes_atomic(path, json.dumps(result, indent=1).encode())
    ctx.barrier()
    return result


def _train_spread(ctx: Context, protocol: str, pool: Pool, tasks: list[Task]) -> list[np.ndarray]:
    """The tasks' predictions; under torchrun each rank trains its share of the chunks and the
    ranks swap results through files (a model's result does not depend on its batch-mates)."""
    config = ctx.preset.classifier
    if ctx.world == 1:
        return train_batched(pool, tasks, config, progress=ctx.progress, desc=f"{protocol} classifiers")
    parts = ctx.out / "classify" / "parts"
    parts.mkdir(parents=True, exist_ok=True)
    chunks = [tasks[i : i + config.chunk] for i in range(0, len(tasks), config.chunk)]
    for number in ctx.mine(list(range(len(chunks)))):
        predicted = train_batched(pool, chunks[number], config, progress=ctx.progress and ctx.main)
        write_arrays_atomic(parts / f"{protocol}-{number}.npz", **{f"arr_{i}": p for i, p in enumerate(predicted)})
    ctx.barrier()
    out = []
    for number, chunk in enumerate(chunks):
        with np.load(parts / f"{protocol}-{number}.npz") as archive:
            out += [archive[f"arr_{i}"] for i in range(len(chunk))]
    return out


# --- stage 4: metrics ----------------------------------------------------------------------


def evaluate_generator(
    synthesizer: Synthesizer, data: PreparedData, test: np.ndarray, train: np.ndarray, label: str,
    classifier: ClassifierConfig, repetitions: int, cache: Path, angle_frames: int = 70,
) -> dict:  # fmt: skip
    """Motion metrics against ground truth and the field's standard metrics for one generator:
    seeds from windows ``test``; the recognition network trained on real windows ``train``."""
    prior = synthesizer.config.model.prior
    skeleton = data.skeleton
    generated = generate_for_windows(synthesizer, data, test)
    truth, seed = data.windows[test, prior:], data.windows[test, :prior]
    per_action, real_reference = {}, {}
    for action in sorted(set(data.labels["action"][test].tolist())):
        mask = data.labels["action"][test] == action
        fps = float(np.median(data.fps[test][mask]))
        per_action[action] = _scalars(metrics.motion_metrics(generated[mask], truth[mask], seed[mask], skeleton, fps))
        real_reference[action] = _scalars(metrics.motion_metrics(truth[mask], truth[mask], seed[mask], skeleton, fps))
    h = min(angle_frames, generated.shape[1])
    fps_all = float(np.median(data.fps[test]))
    curves = {
        "mean_angle_generated_deg": metrics.mean_angle_curve(generated[:, :h], skeleton).tolist(),
        "mean_angle_truth_deg": metrics.mean_angle_curve(truth[:, :h], skeleton).tolist(),
        "angle_error_deg": metrics.angle_error_curve(generated[:, :h], truth[:, :h], skeleton).tolist(),
        "position_error_m": metrics.position_error_curve(generated, truth).tolist(),
        "energy_generated_m_per_s": metrics.motion_energy(generated, fps_all).tolist(),
        "energy_truth_m_per_s": metrics.motion_energy(truth, fps_all).tolist(),
    }
    classes, y = class_indices(data.labels[label])
    flat = flat_clips(data.windows[:, prior:])
    pool = Pool(flat[train], y[train], classes)
    recogniser, mean, std = fit_one(pool, np.arange(len(train)), classifier, seed=0)

    c = synthesizer.config.model
    stochastic = c.kind != "lstm" and c.noise > 0  # a deterministic generator gives the same clips every time

    def sample(rep: int):
        again = rep > 0 and stochastic
        clips = generate_for_windows(synthesizer, data, test, seed=1 + rep * 100003) if again else generated
        return flat_clips(clips), y[test]

    standard = standard_metrics(recogniser, mean, std, flat[test], y[test], sample, repetitions, cache)
    horizons = {
        f"{t / fps_all:.2f}s": curves["position_error_m"][t - 1] for t in (13, 25, 50, 100) if t <= generated.shape[1]
    }
    return {
        "seed_windows": int(len(test)),
        "per_action": per_action,
        "real_reference": real_reference,
        "curves": curves,
        "position_error_at": horizons,
        "standard": standard,
    }  # fmt: skip


def _scalars(values: dict) -> dict:
    """Motion metrics without their curves (curves are reported separately)."""
    out = {}
    for k, v in values.items():
        if isinstance(v, dict):
            out.update(v)
        elif not isinstance(v, list):
            out[k] = v
    return out


def _evaluate_models(ctx: Context, data: PreparedData, held: np.ndarray, runs: dict) -> dict:
    path = ctx.out / "metrics.json"
    if path.is_file():
        return json.loads(path.read_text())
    from motionsynth.data.synthetic.library import cache_dir

    train = np.setdiff1d(np.arange(len(data.windows)), held)
    p = ctx.preset
    out: dict = {"seed_subjects": sorted(set(data.subjects[held].tolist())), "models": {}}
    for key, run in runs.items():
        synthesizer = Synthesizer.from_run(run)
        ctx.say(f"  {key}: motion and standard metrics ({p.repetitions} repetitions)")
        result = evaluate_generator(synthesizer, data, held, train, ctx.label, p.classifier, p.repetitions, cache_dir())
        result["rollouts"] = _rollouts(ctx, key, synthesizer)
        out["models"][key] = result
    write_bytes_atomic(path, json.dumps(out, indent=1).encode())
    return out


def _rollouts(ctx: Context, key: str, synthesizer: Synthesizer) -> dict:
    """10 s and 30 s of every action from stored seeds: per-second drift and pose strips."""
    out = {}
    figures = ctx.out / "figures"
    figures.mkdir(exist_ok=True)
    for seconds in ctx.preset.rollout_seconds:
        affect = "neutral" if "affect" in synthesizer.spec.fields else None
        motions = [
            synthesizer.sample(action=a, affect=affect, seconds=seconds, count=1, seed=0)[0]
            for a in synthesizer.spec.vocab["action"]
        ]
        rows = {m.labels["action"]: metrics.per_second_diagnostics(m) for m in motions}
        last = {a: r[-min(5, len(r)) :] for a, r in rows.items()}
        entry = {
            "bone_length_error_last_5s": {a: float(np.mean([x["bone_length_error"] for x in r])) for a, r in last.items()},
            "energy_first_5s": {a: float(np.mean([x["motion_energy_m_per_s"] for x in r[:5]])) for a, r in rows.items()},
            "energy_last_5s": {a: float(np.mean([x["motion_energy_m_per_s"] for x in r])) for a, r in last.items()},
            "finite": all(x["finite"] for r in rows.values() for x in r),
        }  # fmt: skip
        try:
            from motionsynth.viz.render import pose_strip

            strip = figures / f"rollout-{key}-{seconds:g}s.png"
            pose_strip(motions, strip, poses=12, titles=[m.labels["action"] for m in motions])
            entry["pose_strip"] = str(strip.relative_to(ctx.out))
        except ImportError:
            entry["pose_strip"] = None
        out[f"{seconds:g}s"] = entry
    return out


def with_preset(name: str, **changes) -> Preset:
    """A preset with some fields changed (tests, benchmarks)."""
    return replace(PRESETS[name], **changes)


def evaluate_run(
    run: str | Path, *, data: str | Path | None = None, repetitions: int = 20, progress: bool = True
) -> dict:
    """``motionsynth evaluate``: motion and standard metrics of one run's generator.

    Seeds and real motions: the test split of ``data`` (a prepared folder; default the run's
    own), or of a motion library folder prepared with 20 % of its subjects held out. The
    recognition network is trained on the train split. Data without both splits are refused:
    a recogniser trained on the windows it evaluates would flatter every generator.
    """
    from motionsynth.data.synthetic.library import cache_dir

    run = Path(run)
    synthesizer = Synthesizer.from_run(run)
    if data is None:
        data = json.loads((run / "data.json").read_text())["prepared"]
    path = Path(data)
    if (path / "manifest.json").is_file():
        windows = load_prepared(path)
    else:
        from motionsynth.data.library import read_library

        motions = read_library(path, progress=progress).motions
        if not motions:
            raise DataError(f"--data {path}: neither a prepared folder nor a library with readable motions")
        windows = prepare(motions, PrepareOptions(test_fraction=0.2, seed=0), source=str(path), progress=progress)
    test, train = windows.select("test"), windows.select("train")
    if test.size == 0 or train.size == 0:
        missing = "held-out (test)" if test.size == 0 else "training"
        raise DataError(
            f"{path} holds no {missing} windows: evaluation needs held-out subjects to generate from and training "
            "subjects for the recognition network; give --data with both (a prepared folder with a test split, "
            "or a library folder, of which 20 % of the subjects are then held out)"
        )
    label = "action"
    result = evaluate_generator(
        synthesizer, windows, test, train, label, PRESETS["fast"].classifier, repetitions, cache_dir()
    )
    return {"run": str(run), "step": synthesizer.step, "data": str(path), "label": label, **result}
