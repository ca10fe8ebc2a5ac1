"""``motionsynth reproduce``: the paper's evaluation end to end, resumable.

One module per stage (each keeps its results in ``out``, stamped with a hash of what made them,
and is skipped when they are there and still fresh):
1. ``data``: the library (built-in synthetic, or ``--data PATH``) cut into 125-frame windows;
2. ``generators``: per protocol, model and generator fold a generator that never saw a
   recording of that fold's held-out windows (LOSO scarcity: one more per fraction, trained on
   the subset it augments), then one synthetic continuation per real window;
3. ``classifiers``: the protocols' CNN classifiers on real, real + generated and
   generated-only training sets (and 10 % / 20 % of the real data for LOSO), batched;
4. ``metrics``: angle curves and motion metrics against ground truth, the field's standard
   metrics with a cached recognition evaluator, and 10 s / 30 s rollouts;
5. report: ``report.md``, ``report.html`` and ``results.json`` (workflows.report).
Presets are ``configs/reproduce.toml`` (``presets``).
"""

from __future__ import annotations

import json
import time
from dataclasses import asdict
from pathlib import Path

from motionsynth.core.atomic import write_bytes_atomic
from motionsynth.core.errors import ConfigError, DataError
from motionsynth.data.prepare import parse_window_modes
from motionsynth.generation import generate_for_windows
from motionsynth.training.config import framing
from motionsynth.training.distributed import init_group
from motionsynth.training.distributed import world as distributed_world
from motionsynth.workflows.reproduce.classifiers import classify, set_name
from motionsynth.workflows.reproduce.context import Context, file_stamp
from motionsynth.workflows.reproduce.data import describe, is_prepared, prepared_windows, read_motions
from motionsynth.workflows.reproduce.evaluate import evaluate_run
from motionsynth.workflows.reproduce.generators import jobs, protocols, run_jobs
from motionsynth.workflows.reproduce.metrics import evaluate_generator, evaluate_models
from motionsynth.workflows.reproduce.presets import ABLATIONS, PRESETS, Preset, models, with_preset

__all__ = ["ABLATIONS", "PRESETS", "Preset", "evaluate_generator", "evaluate_run", "generate_for_windows",
           "reproduce", "set_name", "with_preset"]  # fmt: skip
SCARCITY_GENERATORS = ("subset", "full")


def reproduce(
    out: str | Path,
    *,
    preset: str = "fast",
    data: str | Path | None = None,
    label: str = "action",
    strict: bool = False,
    scarcity_generators: str = "subset",
    window_modes: tuple[str, ...] = (),
    window: int = 125,
    seed_frames: int = 25,
    pad: str = "none",
    pattern: str | None = None,
    read_options: dict | None = None,
    progress: bool = True,
) -> dict:
    """Run (or continue) every stage into ``out``; returns results.json's content.

    Example (the smoke preset: minutes on a CPU; "fast" and "paper" are the real evaluation):
        >>> import tempfile, motionsynth
        >>> results = motionsynth.reproduce(f"{tempfile.mkdtemp()}/paper", preset="smoke", progress=False)
        >>> results["classification"]["loso"]["classes"], sorted(results["models"])
        (['knock', 'lift', 'throw', 'walk'], ['attention', 'lstm', 'no-attention'])
    """
    if preset not in PRESETS:
        raise ConfigError(f"unknown preset {preset!r}; valid: {', '.join(PRESETS)}")
    if label not in ("action", "affect"):
        raise ConfigError(f"--label must be action or affect, got {label!r}")
    if scarcity_generators not in SCARCITY_GENERATORS:
        raise ConfigError(f"--scarcity-generators must be subset or full, got {scarcity_generators!r}")
    if data is not None and not Path(data).exists():
        raise DataError(
            f"--data {data} does not exist (expected a Body Movement Library folder, a motion file or a folder of them)"
        )
    parse_window_modes(window_modes)  # a bad mode or framing fails before anything is written
    framing(window, seed_frames)
    out = Path(out)
    p = PRESETS[preset]
    source = str(Path(data).resolve()) if data else f"synthetic:subjects={p.subjects},seed=0"
    rank, world = distributed_world()
    ctx = Context(out, p, label, strict, progress, source, scarcity_generators, rank=rank, world=world,
                  window_modes=tuple(window_modes), window=window, seed_frames=seed_frames, pad=pad, pattern=pattern,
                  read_options=dict(read_options or {}))  # fmt: skip
    scanned = None  # the user's data are read before anything is written: unreadable data leave nothing behind
    if ctx.main and data is not None and not is_prepared(ctx):
        ctx.say(f"[1/5] data ({source})")
        scanned = ctx.timed("data", read_motions, ctx, data)
    out.mkdir(parents=True, exist_ok=True)
    if world > 1:
        import torch.distributed as dist

        if not dist.is_initialized():
            init_group("gloo")  # barriers only; each run trains alone
    if ctx.main:
        _check_settings(ctx)
    ctx.barrier()
    started = time.time()
    if scanned is None:
        ctx.say(f"[1/5] data ({source})")
    windows = ctx.timed("data", prepared_windows, ctx, data, scanned) if ctx.main else None
    ctx.barrier()
    windows = windows if windows is not None else prepared_windows(ctx, data)  # the other ranks read rank 0's
    ctx.data_stamp = file_stamp(out / "data" / "prepared" / "windows.npz")
    evaluated = models(p, label, framing(window, seed_frames))
    plans = protocols(ctx, windows)
    todo = jobs(ctx, windows, plans, evaluated)
    ctx.say(f"[2/5] generators: {len(todo)} ({len(evaluated)} models; LOSO scarcity generators: {scarcity_generators})"
            + (f", spread over {world} processes" if world > 1 else ""))  # fmt: skip
    generated = run_jobs(ctx, windows, todo)
    ctx.say("[3/5] classifiers")
    classification = {
        protocol: ctx.timed("classifiers", classify, ctx, protocol, plan, windows, generated, todo, list(evaluated))
        for protocol, plan in plans.items()
    }
    ctx.say("[4/5] metrics and rollouts")
    first = {k: generated["loso", k, 0, 1.0].run for k in evaluated}
    if not ctx.main:
        ctx.barrier()  # rank 0 measures and writes the report
        return {}
    evaluation = ctx.timed("metrics", evaluate_models, ctx, windows, plans["loso"][1][0], first)
    ctx.say("[5/5] report")
    from motionsynth.workflows.report import write_report

    results = {
        "preset": asdict(p),
        "label": label,
        "strict_generator_folds": strict,
        "scarcity_generators": scarcity_generators,
        "data": describe(ctx, windows),
        "models": {k: {"name": name, "config": config.to_dict()} for k, (name, config) in evaluated.items()},
        "generator_folds": {
            protocol: [{"held_out_windows": int(len(h)), "held_out_subjects": sorted(set(windows.subjects[h].tolist()))} for h in held]
            for protocol, (_, held) in plans.items()
        },
        "generators": len(todo),
        "classification": classification,
        "evaluation": evaluation,
        "timings_s": {**ctx.timings, "total_this_session": time.time() - started},
    }  # fmt: skip
    write_report(out, results)
    ctx.say(f"report: {out / 'report.md'}, {out / 'report.html'}, {out / 'results.json'}")
    ctx.barrier()
    return results


def _check_settings(ctx: Context) -> None:
    """An output folder that holds results must have been made with the same settings; one
    whose first stage never finished (e.g. unreadable --data) takes the new ones."""
    settings = {"preset": ctx.preset.name, "label": ctx.label, "strict": ctx.strict, "source": ctx.source,
                "scarcity_generators": ctx.scarcity_generators, "window_modes": list(ctx.window_modes),
                "window": ctx.window, "seed_frames": ctx.seed_frames, "pad": ctx.pad,
                "pattern": ctx.pattern, "read_options": ctx.read_options}  # fmt: skip
    path = ctx.out / "settings.json"
    if path.is_file() and (ctx.out / "data" / "prepared").is_dir():
        before = json.loads(path.read_text())
        before.setdefault("scarcity_generators", "full")  # folders from before the options
        before.setdefault("window_modes", [])
        before.setdefault("pattern", None)
        before.setdefault("read_options", {})
        before.update({k: before.get(k, v) for k, v in (("window", 125), ("seed_frames", 25), ("pad", "none"))})
        if before != settings:
            changed = ", ".join(f"{k} {before.get(k)!r} -> {v!r}" for k, v in settings.items() if before.get(k) != v)
            raise ConfigError(f"{ctx.out} holds a reproduction with other settings ({changed}); use a new --out")
    else:
        write_bytes_atomic(path, json.dumps(settings, indent=2).encode())
