"""``motionsynth quickstart``: the whole pipeline on the built-in synthetic library, on a CPU.

Build the synthetic library, prepare it (6 of 30 subjects held out), train the Attention
WGAN-GP with the CPU-sized ``quickstart`` preset, generate samples of every action from seeds
of the held-out subjects, and check them (bone lengths, continuity at the seam, motion that
does not freeze, the run's own control classifier).
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import torch

from motionsynth.core.atomic import write_bytes_atomic
from motionsynth.core.errors import MotionsynthError
from motionsynth.data.prepare import PrepareOptions, load_prepared, prepare, save_prepared
from motionsynth.data.synthetic import SyntheticSpec, load_synthetic
from motionsynth.evaluation import metrics
from motionsynth.formats.npz import write_npz
from motionsynth.generation import Synthesizer
from motionsynth.models import ControlClassifier
from motionsynth.training.config import Config
from motionsynth.training.run import train

SAMPLES_PER_ACTION = 16
STEPS = 4  # 25 seed frames + 4 x 25 generated = 125, as the paper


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
    config: str = "quickstart",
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
    report = check_samples(run, data_path, out / "samples.npz")
    report["data"] = "SYNTHETIC (motionsynth's built-in library; not motion capture)"
    report["run"] = str(run)
    report["pictures"] = draw_pictures(out / "samples.npz", out, progress) if pictures else {}
    write_bytes_atomic(out / "quickstart.json", json.dumps(report, indent=2).encode())
    return report


def draw_pictures(samples: Path, out: Path, progress: bool) -> dict:
    """A GIF and a pose strip of one sample per action (needs the viz extra), and the viewer page."""
    from motionsynth.formats.npz import read_npz
    from motionsynth.viz.viewer import write_viewer

    motions = read_npz(samples)
    first = list({m.labels["action"]: m for m in reversed(motions)}.values())[::-1]
    written = {"viewer": str(write_viewer(motions, out / "samples.html"))}
    try:
        import matplotlib  # noqa: F401
    except ImportError:
        written["note"] = "install motionsynth[viz] for samples.gif and samples-strip.png"
        return written
    from motionsynth.viz.render import pose_strip, render_animation

    written["gif"] = str(render_animation(first, out / "samples.gif", fps=10, progress=progress))
    written["pose_strip"] = str(pose_strip(first, out / "samples-strip.png"))
    return written


def _test_seeds(data, action: str, count: int) -> np.ndarray:
    index = np.flatnonzero((data.split == "test") & (data.labels["action"] == action))
    if index.size == 0:
        raise MotionsynthError(f"the prepared data hold no test windows of {action!r}")
    return index[np.linspace(0, index.size - 1, min(count, index.size)).astype(int)]


def check_samples(run: Path, data_path: Path, samples_path: Path, step: int | None = None) -> dict:
    """Generate from held-out subjects' seeds for every action and measure the results."""
    data = load_prepared(data_path)
    synthesizer = Synthesizer.from_run(run, step=step)
    config, normaliser, spec, skeleton, payload = (
        synthesizer.config,
        synthesizer.normaliser,
        synthesizer.spec,
        synthesizer.skeleton,
        synthesizer.payload,
    )
    classifier = ControlClassifier(config.model)
    classifier.load_state_dict(payload["trainer"]["networks"]["classifier"])
    classifier.eval()
    prior_frames = config.model.prior
    motions, per_action = [], {}
    for action in spec.vocab["action"]:
        index = _test_seeds(data, action, SAMPLES_PER_ACTION)
        windows = normaliser.transform(data.windows[index]).reshape(len(index), data.windows.shape[1], -1)
        labels = [
            {"action": action, **{f: str(data.labels[f][i]) for f in spec.fields if f != "action"}} for i in index
        ]
        control = np.stack([spec.encode(label) for label in labels])
        generated = synthesizer.continue_normalised(windows[:, :prior_frames], control, STEPS, seed=0)
        sequences = np.concatenate([windows[:, :prior_frames], generated], axis=1)
        motions += synthesizer.to_motions(
            sequences,
            labels,
            [float(data.fps[i]) for i in index],
            seed_frames=prior_frames,
            seed_subjects=[str(data.subjects[i]) for i in index],
        )
        per_action[action] = _measure(
            data, index, sequences, normaliser, skeleton, classifier, spec, action, prior_frames
        )
    write_npz(motions, samples_path)
    summary = {k: float(np.mean([v[k] for v in per_action.values()])) for k in next(iter(per_action.values()))}
    checks = {
        "bone_length_error_below_5_percent": summary["bone_length_error"] < 0.05,
        "seam_jump_at_most_twice_real_step": summary["seam_jump_ratio"] <= 2.0,
        "temporal_spread_at_least_half_real": summary["temporal_spread_ratio"] >= 0.5,
        "classifier_agrees_80_percent": summary["classifier_agreement"] >= 0.8,
    }
    return {
        "summary": summary,
        "per_action": per_action,
        "checks": checks,
        "all_checks_pass": all(checks.values()),
        "samples": str(samples_path),
    }


def _measure(data, index, sequences, normaliser, skeleton, classifier, spec, action, prior_frames) -> dict:
    real = data.windows[index].astype(np.float64)  # (N, 125, J, 3) metres
    generated = normaliser.inverse(sequences).reshape(real.shape).astype(np.float64)
    future = generated[:, prior_frames:]
    real_step = float(np.median(metrics.frame_steps(real)))
    chunks = torch.from_numpy(
        sequences[:, prior_frames:].reshape(-1, classifier.config.future, sequences.shape[-1]).astype(np.float32)
    )
    with torch.no_grad():
        predicted = classifier(chunks)[:, spec.slices()["action"]].argmax(-1).numpy()
    return {
        "bone_length_error": metrics.bone_length_error(
            future, metrics.bone_lengths(real, skeleton.bones).mean(axis=1), skeleton.bones
        ),
        "seam_jump_ratio": float(np.mean(metrics.seam_jump(generated[:, :prior_frames], future)) / real_step),
        "temporal_spread_ratio": metrics.temporal_spread(future) / metrics.temporal_spread(real[:, prior_frames:]),
        "classifier_agreement": float(np.mean(predicted == spec.index("action", action))),
        "real_median_frame_step_m": real_step,
    }
