"""Stage 4: angle curves and motion metrics against ground truth, the field's standard metrics
and 10 s / 30 s rollouts, for each model's first LOSO generator (also ``motionsynth evaluate``).

Curves and horizons are in seconds, per action: gait cycles are stretched to 125 frames (about
105 fps) while other actions are windowed at 30 fps, so a frame means a different time for each.
"""

from __future__ import annotations

import numpy as np

from motionsynth.core.atomic import write_bytes_atomic
from motionsynth.data.prepare import PreparedData
from motionsynth.evaluation import metrics, quality
from motionsynth.evaluation.recogniser import Evaluator, evaluator_of, flat
from motionsynth.generation import Synthesizer, generate_for_windows
from motionsynth.training.checkpoint import checkpoints
from motionsynth.workflows.reproduce.context import Context, file_stamp, read_if_fresh, stamped, value_stamp

ANGLE_SECONDS = 70 / 30  # the paper's Fig. 6 horizon: 70 frames at 30 fps
HORIZONS_S = (0.4, 0.8, 1.6, 3.2)


def evaluate_generator(
    synthesizer: Synthesizer, data: PreparedData, test: np.ndarray, evaluator: Evaluator, label: str, repetitions: int
) -> dict:
    """Motion metrics against ground truth and the field's standard metrics for one generator,
    seeded by the windows ``test`` (held out from it and from ``evaluator``'s training)."""
    prior = synthesizer.config.model.prior
    skeleton = data.skeleton
    generated = generate_for_windows(synthesizer, data, test)
    truth, seed = data.windows[test, prior:], data.windows[test, :prior]
    per_action, real_reference, curves, horizons = {}, {}, {}, {}
    for action in sorted(set(data.labels["action"][test].tolist())):
        mask = data.labels["action"][test] == action
        fps = float(np.median(data.fps[test][mask]))
        g, t = generated[mask], truth[mask]
        per_action[action] = _scalars(metrics.motion_metrics(g, t, seed[mask], skeleton, fps))
        real_reference[action] = _scalars(metrics.motion_metrics(t, t, seed[mask], skeleton, fps))
        h = min(g.shape[1], max(2, int(round(ANGLE_SECONDS * fps))))
        position = metrics.position_error_curve(g, t)
        curves[action] = {
            "fps": fps,
            "seconds": ((np.arange(g.shape[1]) + 1) / fps).tolist(),
            "angle_frames": h,
            "mean_angle_generated_deg": metrics.mean_angle_curve(g[:, :h], skeleton).tolist(),
            "mean_angle_truth_deg": metrics.mean_angle_curve(t[:, :h], skeleton).tolist(),
            "angle_error_deg": metrics.angle_error_curve(g[:, :h], t[:, :h], skeleton).tolist(),
            "position_error_m": position.tolist(),
            "energy_generated_m_per_s": metrics.motion_energy(g, fps).tolist(),
            "energy_truth_m_per_s": metrics.motion_energy(t, fps).tolist(),
        }
        horizons[action] = {
            f"{s:g}s": float(position[int(round(s * fps)) - 1]) for s in HORIZONS_S if round(s * fps) <= len(position)
        }
    c = synthesizer.config.model
    stochastic = c.kind != "lstm" and c.noise > 0  # a deterministic generator gives the same clips every time
    y = evaluator.labels(data.labels[label][test])
    real_features, _ = evaluator.features(flat(truth))
    first = evaluator.features(flat(generated))

    def sample(rep: int):
        if rep == 0 or not stochastic:
            return first
        return evaluator.features(flat(generate_for_windows(synthesizer, data, test, seed=1 + rep * 100003)))

    standard = quality.set_statistics(sample, real_features, y, evaluator.classes, repetitions)
    standard["evaluator"] = {"accuracy_on_held_out_real": evaluator.accuracy, "recall": evaluator.recall,
                             "key": evaluator.key, "label": label}  # fmt: skip
    return {
        "seed_windows": int(len(test)),
        "per_action": per_action,
        "real_reference": real_reference,
        "curves": curves,
        "position_error_at": horizons,
        "standard": standard,
    }


def _scalars(values: dict) -> dict:
    """Motion metrics without their curves (curves are reported separately)."""
    out = {}
    for k, v in values.items():
        if isinstance(v, dict):
            out.update(v)
        elif not isinstance(v, list):
            out[k] = v
    return out


def evaluate_models(ctx: Context, data: PreparedData, held: np.ndarray, runs: dict) -> dict:
    """Every model's first LOSO generator, seeded by its held-out subjects' windows."""
    from motionsynth.data.synthetic.library import cache_dir

    stamp = value_stamp({k: file_stamp(checkpoints(r)[-1]) for k, r in runs.items()} | {"data": ctx.data_stamp})
    path = ctx.out / "metrics.json"
    fresh = read_if_fresh(path, stamp)
    if fresh is not None:
        return fresh
    p = ctx.preset
    train = np.setdiff1d(np.arange(len(data.windows)), held)
    synthesizers = {key: Synthesizer.from_run(run) for key, run in runs.items()}
    prior = next(iter(synthesizers.values())).config.model.prior
    evaluator = evaluator_of(data, train, held, ctx.label, prior, p.classifier, cache_dir())
    out: dict = {"seed_subjects": sorted(set(data.subjects[held].tolist())), "models": {}}
    for key, synthesizer in synthesizers.items():
        ctx.say(f"  {key}: motion and standard metrics ({p.repetitions} repetitions)")
        result = evaluate_generator(synthesizer, data, held, evaluator, ctx.label, p.repetitions)
        result["rollouts"] = rollouts(ctx, key, synthesizer)
        out["models"][key] = result
    write_bytes_atomic(path, stamped(out, stamp))
    return out


def rollouts(ctx: Context, key: str, synthesizer: Synthesizer) -> dict:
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
