"""``motionsynth quickstart``: the whole pipeline on the built-in synthetic library, on a CPU.

Build the synthetic library, prepare it (6 of 30 subjects held out), train the improved
model (docs/improved-model.md) with its CPU-sized preset, generate samples of every action from
seeds of the held-out subjects, and check them against the held-out real data: bone lengths,
continuity at the seam, motion that does not freeze, the action as recognised by a network
trained on real data only, and 30 s rollouts (bones, acceleration, energy, alive).
"""

from __future__ import annotations

import json
import sys
from pathlib import Path

import numpy as np

from motionsynth.core.atomic import write_bytes_atomic
from motionsynth.core.errors import MotionsynthError
from motionsynth.data.prepare import PrepareOptions, load_prepared, prepare, save_prepared
from motionsynth.data.synthetic import SyntheticSpec, load_synthetic
from motionsynth.evaluation import metrics
from motionsynth.evaluation.classify import ClassifierConfig
from motionsynth.evaluation.recogniser import evaluator_of, flat
from motionsynth.formats.npz import write_npz
from motionsynth.generation import Synthesizer
from motionsynth.training.config import Config
from motionsynth.training.run import train

SAMPLES_PER_ACTION = 16
STEPS = 4  # 25 seed frames + 4 x 25 generated = 125, as the paper
ROLLOUT_SECONDS = 30.0
DEMO_TIMELINE = "walk:3,knock:4,lift:4,throw:4"  # 15 s through all four actions (timeline.gif)
MEASURED_TIMELINE = "walk:5,knock:5,lift:5,throw:5"  # room to judge each segment from 1 s in
EVALUATOR = ClassifierConfig(steps=2400, batch_size=32, hidden=32, features=32)  # as compare --preset quick


def prepared_data(folder: Path, spec: SyntheticSpec, progress: bool) -> Path:
    """The synthetic library prepared once in ``folder/prepared`` (reused when present)."""
    path = folder / "prepared"
    if not (path / "manifest.json").is_file():
        motions = load_synthetic(spec, progress=progress)
        data = prepare(
            motions,
            PrepareOptions(test_fraction=0.2, seed=0),
            source=f"synthetic:subjects={spec.subjects},seed={spec.seed}",
            progress=progress,
        )
        save_prepared(data, path, overwrite=True)
    return path


def quickstart(
    out: str | Path,
    *,
    iterations: int | None = None,
    config: str = "improved",
    progress: bool = True,
    pictures: bool = True,
) -> dict:
    """Run the main job into ``out``; returns (and writes ``out/quickstart.json``) the checks."""
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    spec = SyntheticSpec()
    data_path = prepared_data(out, spec, progress)
    overrides = [f"train.iterations={iterations}"] if iterations else []
    run = train(Config.from_toml(config, overrides), data_path, out / "runs", progress=progress)
    _say(progress, f"checking samples and {ROLLOUT_SECONDS:g} s rollouts of every action against held-out real data")
    report = check_samples(run, data_path, out / "samples.npz")
    _say(progress, f"measuring the timeline {MEASURED_TIMELINE} ({SAMPLES_PER_ACTION} takes)")
    report["timeline"] = measure_timeline(run, data_path)
    report["data"] = "SYNTHETIC (motionsynth's built-in library; not motion capture)"
    report["run"] = str(run)
    if pictures:
        _say(progress, "drawing real and generated side by side (samples.gif, pose strips, timeline.gif)")
    report["pictures"] = draw_pictures(run, data_path, out, progress) if pictures else {}
    write_bytes_atomic(out / "quickstart.json", json.dumps(report, indent=2).encode())
    return report


def _say(progress: bool, text: str) -> None:
    """A stage line on stderr (stdout carries the report)."""
    if progress:
        print(text, file=sys.stderr, flush=True)


def draw_pictures(run: Path, data_path: Path, out: Path, progress: bool) -> dict:
    """Real and generated side by side (needs the viz extra): a GIF of one held-out real window
    per action above the continuation of its seed, the same as a pose strip, a pose strip of
    30 s rollouts with the real window on top, and the viewer page of every sample."""
    from motionsynth.core.motion import Motion
    from motionsynth.evaluation.scoreboard import rollout_positions
    from motionsynth.formats.npz import read_npz
    from motionsynth.viz.viewer import write_viewer

    written = {"viewer": str(write_viewer(read_npz(out / "samples.npz"), out / "samples.html"))}
    try:
        import matplotlib  # noqa: F401
    except ImportError:
        written["note"] = "install motionsynth[viz] for samples.gif and samples-strip.png"
        return written
    from motionsynth.viz.render import pose_strip, render_animation

    data = load_prepared(data_path)
    synthesizer = Synthesizer.from_run(run)
    real, generated, long, titles, long_titles = [], [], [], [], []
    for action in synthesizer.spec.vocab["action"]:
        seed = _test_seeds(data, action, SAMPLES_PER_ACTION)[:1]
        fps = float(data.fps[seed[0]])
        real.append(Motion(data.windows[seed[0]], fps, data.skeleton, labels={"action": action}, source="real"))
        short, _ = rollout_positions(synthesizer, data, seed, data.windows.shape[1] / fps)
        generated.append(Motion(short[0], fps, data.skeleton, labels={"action": action}, source="generated"))
        positions, rate = rollout_positions(synthesizer, data, seed, ROLLOUT_SECONDS)
        long += [real[-1], Motion(positions[0], rate, data.skeleton, labels={"action": action}, source="generated")]
        long_titles += [f"real {action} (held-out subject)", f"generated {action}: {ROLLOUT_SECONDS:g} s from its seed"]
    titles = [f"real {m.labels['action']}" for m in real] + [f"generated {m.labels['action']}" for m in generated]
    written["gif"] = str(
        render_animation(real + generated, out / "samples.gif", fps=10, titles=titles, progress=progress)
    )
    pairs = [m for pair in zip(real, generated, strict=True) for m in pair]
    pair_titles = [t for a in range(len(real)) for t in (titles[a], titles[len(real) + a])]
    written["pose_strip"] = str(pose_strip(pairs, out / "samples-strip.png", titles=pair_titles))
    written["rollout_strip"] = str(pose_strip(long, out / "rollouts-strip.png", poses=12, titles=long_titles))
    return {**written, **draw_timeline(synthesizer, data, out, progress)}


def draw_timeline(synthesizer: Synthesizer, data, out: Path, progress: bool) -> dict:
    """The DEMO_TIMELINE take from a held-out walk's seed: ``timeline.gif`` and
    ``timeline-strip.png``, each pose labelled with its segment."""
    from motionsynth.viz.render import pose_strip, render_animation

    walk = _test_seeds(data, "walk", 1)
    seed = synthesizer.normaliser.transform(data.windows[walk, : synthesizer.config.model.prior])
    take = synthesizer.sample(timeline=DEMO_TIMELINE, seeds=seed.reshape(1, seed.shape[1], -1),
                              fps=float(data.fps[walk[0]]), seed=0)  # fmt: skip
    title = [" \u2192 ".join(f"{s['action']} {s['seconds']:g} s" for s in take[0].segments)]  # walk 3 s → knock 4 s ...
    return {
        "timeline_gif": str(render_animation(take, out / "timeline.gif", fps=10, titles=title, progress=progress)),
        "timeline_strip": str(pose_strip(take, out / "timeline-strip.png", poses=16, titles=title)),
    }


def measure_timeline(run: Path, data_path: Path, samples: int = SAMPLES_PER_ACTION) -> dict:
    """``samples`` takes of MEASURED_TIMELINE from the run's stored seeds, measured as
    ``benchmarks/bench_timeline.py`` measures them (evaluation/timeline.py): seams against the
    held-out real frame steps, and each segment's recognition by the real-trained evaluator."""
    from motionsynth.data.synthetic.library import cache_dir
    from motionsynth.evaluation.timeline import measure_takes, real_steps

    data = load_prepared(data_path)
    synthesizer = Synthesizer.from_run(run)
    prior = synthesizer.config.model.prior
    train_index, test = data.select("train"), data.select("test")
    evaluator = evaluator_of(data, train_index, test, "action", prior, EVALUATOR, cache_dir())
    takes = synthesizer.sample(timeline=MEASURED_TIMELINE, count=samples, seed=11)
    cycles = tuple(data.manifest["options"]["cycle_actions"])
    measured = measure_takes(takes, real_steps(data, test), evaluator, data.windows.shape[1], prior, cycles)
    return {"timeline": MEASURED_TIMELINE, "transition": "reseed", **measured,
            "goals": "jump_over_real_step <= 2 at every boundary; recognised >= 0.8 in every segment",
            "meets_goals": all(b["jump_over_real_step"] <= 2 for b in measured["boundaries"])
            and all(s["recognised"] >= 0.8 for s in measured["segments"])}  # fmt: skip


def _test_seeds(data, action: str, count: int) -> np.ndarray:
    index = np.flatnonzero((data.split == "test") & (data.labels["action"] == action))
    if index.size == 0:
        raise MotionsynthError(f"the prepared data hold no test windows of {action!r}")
    return index[np.linspace(0, index.size - 1, min(count, index.size)).astype(int)]


def check_samples(run: Path, data_path: Path, samples_path: Path, step: int | None = None) -> dict:
    """Generate from held-out subjects' seeds for every action and measure the results against
    the held-out real windows; the recogniser is trained on the real training split only."""
    from motionsynth.data.synthetic.library import cache_dir
    from motionsynth.evaluation.scoreboard import real_reference, rollout_measures

    data = load_prepared(data_path)
    synthesizer = Synthesizer.from_run(run, step=step)
    normaliser, spec, skeleton = synthesizer.normaliser, synthesizer.spec, synthesizer.skeleton
    prior_frames = synthesizer.config.model.prior
    test, train_index = data.select("test"), data.select("train")
    labels = data.labels["action"]
    evaluator = evaluator_of(data, train_index, test, "action", prior_frames, EVALUATOR, cache_dir())
    real = real_reference(data, test, prior_frames, synthesizer.config.model.future)
    motions, per_action, rollouts = [], {}, {}
    for action in spec.vocab["action"]:
        index = _test_seeds(data, action, SAMPLES_PER_ACTION)
        windows = normaliser.transform(data.windows[index]).reshape(len(index), data.windows.shape[1], -1)
        seed_labels = [
            {"action": action, **{f: str(data.labels[f][i]) for f in spec.fields if f != "action"}} for i in index
        ]
        control = np.stack([spec.encode(label) for label in seed_labels])
        generated = synthesizer.continue_normalised(windows[:, :prior_frames], control, STEPS, seed=0)
        sequences = np.concatenate([windows[:, :prior_frames], generated], axis=1)
        motions += synthesizer.to_motions(
            sequences, seed_labels, [float(data.fps[i]) for i in index], seed_frames=prior_frames,
            seed_subjects=[str(data.subjects[i]) for i in index],
        )  # fmt: skip
        per_action[action] = _measure(data, index, sequences, normaliser, skeleton, evaluator, action, prior_frames)
        all_test = test[labels[test] == action]
        rollouts[action] = rollout_measures(
            synthesizer, data, all_test, ROLLOUT_SECONDS, SAMPLES_PER_ACTION, real[action]
        )
    write_npz(motions, samples_path)
    summary = {k: float(np.mean([v[k] for v in per_action.values()])) for k in next(iter(per_action.values()))}
    checks = {
        "bone_length_error_below_5_percent": summary["bone_length_error"] < 0.05,
        "seam_jump_at_most_twice_real_step": summary["seam_jump_ratio"] <= 2.0,
        "temporal_spread_at_least_half_real": summary["temporal_spread_ratio"] >= 0.5,
        "real_data_recogniser_agrees_80_percent": summary["recogniser_agreement"] >= 0.8,
        "rollout_30s_bones_within_half_percent": all(r["bone_error_max_per_second"] < 0.005 for r in rollouts.values()),
        "rollout_30s_acceleration_within_0.67_1.5x_real": all(
            0.67 <= r["acceleration_25_30s_over_real"] <= 1.5 for r in rollouts.values()
        ),
        "rollout_30s_energy_within_0.67_1.5x_real": all(
            0.67 <= r["energy_25_30s_over_real"] <= 1.5 for r in rollouts.values()
        ),
        "rollout_30s_alive": not any(r["frozen"] or r["exploding"] for r in rollouts.values()),
    }
    return {
        "summary": summary,
        "per_action": per_action,
        "rollouts_30s": rollouts,
        "recogniser": {"accuracy_on_held_out_real": evaluator.accuracy, "trained_on": "real training split only"},
        "checks": checks,
        "all_checks_pass": all(checks.values()),
        "samples": str(samples_path),
    }


def _measure(data, index, sequences, normaliser, skeleton, evaluator, action, prior_frames) -> dict:
    real = data.windows[index].astype(np.float64)  # (N, 125, J, 3) metres
    generated = normaliser.inverse(sequences).reshape(real.shape).astype(np.float64)
    future = generated[:, prior_frames:]
    real_step = float(np.median(metrics.frame_steps(real)))
    _, predicted = evaluator.features(flat(future))
    return {
        "bone_length_error": metrics.bone_length_error(
            future, metrics.bone_lengths(real, skeleton.bones).mean(axis=1), skeleton.bones
        ),
        "seam_jump_ratio": float(np.mean(metrics.seam_jump(generated[:, :prior_frames], future)) / real_step),
        "temporal_spread_ratio": metrics.temporal_spread(future) / metrics.temporal_spread(real[:, prior_frames:]),
        "recogniser_agreement": float(np.mean(predicted == evaluator.classes.index(action))),
        "real_median_frame_step_m": real_step,
    }
