"""Stage 3: the protocols' CNN classifiers on real, real + generated and generated-only training
sets (and, for LOSO, on 10 % / 20 % of the real data), trained together, batched.

Every task's windows are written to ``classify/<protocol>-tasks.npz`` so that anyone can check
from disk that no classifier, nor the generator whose windows it trained on, saw a recording
it is tested on (tests/test_reproduce.py does).
"""

from __future__ import annotations

import zlib
from dataclasses import asdict

import numpy as np

from motionsynth.core.atomic import write_arrays_atomic, write_bytes_atomic
from motionsynth.data.prepare import PreparedData
from motionsynth.evaluation.classify import Pool, Task, class_indices, flat_clips, train_batched
from motionsynth.evaluation.protocols import f1_per_class, scarce_fold, summarise, wilcoxon
from motionsynth.workflows.reproduce.context import Context, read_if_fresh, stamped, value_stamp
from motionsynth.workflows.reproduce.presets import SCARCITY_MODELS


def set_name(key: str | None, mix: str, fraction: float) -> str:
    """E.g. "real", "real+attention", "attention only", "real@10%"."""
    base = "real" if key is None else (f"real+{key}" if mix == "real+" else f"{key} only")
    return base if fraction >= 1.0 else f"{base}@{round(fraction * 100)}%"


def classify(
    ctx: Context, protocol: str, plan, data: PreparedData, generated: dict, jobs: list, keys: list[str]
) -> dict:
    folds, held = plan
    p = ctx.preset
    mine = [j for j in jobs if j.protocol == protocol]
    stamp = value_stamp({"generators": sorted((j.folder, generated[j.name].stamp) for j in mine),
                         "data": ctx.data_stamp, "classifier": asdict(p.classifier),
                         "label": ctx.label,
                         "scarcity_generators": ctx.scarcity_generators if protocol == "loso" else None})  # fmt: skip
    path = ctx.out / "classify" / f"{protocol}.json"
    fresh = read_if_fresh(path, stamp)
    if fresh is not None:
        return fresh
    classes, y = class_indices(data.labels[ctx.label])
    n = len(data.windows)
    prior = data.windows.shape[1] - generated[mine[0].name].clips.shape[1]
    clips, offset = [flat_clips(data.windows[:, prior:])], {}
    for job in mine:
        offset[job.name] = n * len(clips)
        clips.append(flat_clips(generated[job.name].clips))
    pool = Pool(np.concatenate(clips), np.tile(y, len(clips)), classes)
    del clips
    fractions = (1.0, *p.scarcity) if protocol == "loso" else (1.0,)
    tasks, meta, sources = [], [], []
    for fold in folds:
        for fraction in fractions:
            scarce_generators = fraction < 1.0 and ctx.scarcity_generators == "subset"
            by_key = {
                j.key: j
                for j in mine
                if j.fold == fold.generator and j.fraction == (fraction if scarce_generators else 1.0)
            }
            train = scarce_fold(fold, held[fold.generator], by_key[keys[0]].train if scarce_generators else None, y, fraction) \
                if fraction < 1.0 else fold.train  # fmt: skip
            sets = [(None, "", train, "")]
            for key in keys if fraction >= 1.0 else [k for k in keys if k in SCARCITY_MODELS]:
                synth = train + offset[by_key[key].name]
                sets.append((key, "real+", np.concatenate([train, synth]), by_key[key].folder))
                if fraction >= 1.0:
                    sets.append((key, "only", synth, by_key[key].folder))
            for key, mix, index, source in sets:
                name = set_name(key, mix, fraction)
                task_seed = zlib.crc32(f"{name}/{fold.index}".encode())
                tasks.append(Task(f"{protocol}/{name}/{fold.name}", index, fold.test, task_seed))
                meta.append((name, fold, fraction))
                sources.append(source)
    ctx.say(f"  {protocol}: {len(tasks)} classifiers ({len(folds)} folds), {p.classifier.steps} steps each, batched")
    predictions = _train_spread(ctx, protocol, pool, tasks)
    result = _summary(ctx, protocol, folds, classes, y, meta, predictions, fractions, keys)
    if ctx.main:
        path.parent.mkdir(parents=True, exist_ok=True)
        _write_tasks(ctx, protocol, tasks, sources, n)
        write_bytes_atomic(path, stamped(result, stamp))
    ctx.barrier()
    return result


def _write_tasks(ctx: Context, protocol: str, tasks: list, sources: list[str], n: int) -> None:
    """Each task's real training windows, the generator folder of its synthetic ones, and its
    test windows (indices into data/prepared)."""
    arrays = {}
    for i, (task, source) in enumerate(zip(tasks, sources, strict=True)):
        arrays[f"name_{i}"] = np.array(task.name)
        arrays[f"real_{i}"] = task.train[task.train < n]
        arrays[f"seeded_{i}"] = task.train[task.train >= n] % n  # the windows its synthetic ones continue
        arrays[f"generator_{i}"] = np.array(source)
        arrays[f"test_{i}"] = task.test
    write_arrays_atomic(ctx.out / "classify" / f"{protocol}-tasks.npz", count=np.array(len(tasks)), **arrays)


def _summary(ctx, protocol, folds, classes, y, meta, predictions, fractions, keys) -> dict:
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
        for key in keys if fraction >= 1.0 else [k for k in keys if k in SCARCITY_MODELS]:
            a, b = set_name(None, "", fraction), set_name(key, "real+", fraction)
            tests[f"{b} vs {a}"] = wilcoxon(sets[a]["macro_f1"], sets[b]["macro_f1"])
    if "lstm" in keys and "attention" in keys:
        tests["attention only vs lstm only"] = wilcoxon(
            sets["lstm only"]["macro_f1"], sets["attention only"]["macro_f1"]
        )
    return {
        "protocol": protocol,
        "label": ctx.label,
        "classes": classes,
        "folds": [{"name": f.name, "test_windows": int(len(f.test)), "generator_fold": f.generator} for f in folds],
        "sets": sets,
        "wilcoxon": tests,
        "classifier": asdict(ctx.preset.classifier),
        "scarcity_generators": ctx.scarcity_generators if protocol == "loso" else None,
    }  # fmt: skip


def even_chunks(tasks: list, most: int, world: int) -> list[list]:
    """``tasks`` cut into chunks of at most ``most``, as many as a multiple of ``world`` (where
    there are tasks enough) and of sizes within one of each other, so that every rank trains
    as many models: 330 tasks on 2 ranks are 6 chunks of 55, not 5 of 64 and one of 10, and
    50 are two chunks of 25, not one that leaves the second rank idle."""
    count = -(-len(tasks) // most)
    count = min(len(tasks), -(-count // world) * world)
    bounds = np.linspace(0, len(tasks), count + 1).round().astype(int)
    return [tasks[a:b] for a, b in zip(bounds[:-1], bounds[1:])]


def _train_spread(ctx: Context, protocol: str, pool: Pool, tasks: list[Task]) -> list[np.ndarray]:
    """The tasks' predictions; under torchrun each rank trains its share of the chunks and the
    ranks swap results through files (a model's result does not depend on its batch-mates)."""
    config = ctx.preset.classifier
    if ctx.world == 1:
        return train_batched(pool, tasks, config, progress=ctx.progress, desc=f"{protocol} classifiers")
    parts = ctx.out / "classify" / "parts"
    parts.mkdir(parents=True, exist_ok=True)
    chunks = even_chunks(tasks, config.chunk, ctx.world)
    for number in ctx.mine(list(range(len(chunks)))):
        predicted = train_batched(pool, chunks[number], config, progress=ctx.progress and ctx.main)
        write_arrays_atomic(parts / f"{protocol}-{number}.npz", **{f"arr_{i}": p for i, p in enumerate(predicted)})
    ctx.barrier()
    out = []
    for number, chunk in enumerate(chunks):
        with np.load(parts / f"{protocol}-{number}.npz") as archive:
            out += [archive[f"arr_{i}"] for i in range(len(chunk))]
    return out
