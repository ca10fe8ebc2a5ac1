"""The scoreboard's measures of one model against real held-out data (docs/evaluation.md,
"Scoreboard"): the real reference values, the classification accuracy score and the long-horizon
rollout measures. ``motionsynth compare`` (workflows/compare.py) and the quickstart's checks
both measure with these.
"""

from __future__ import annotations

import numpy as np
from sklearn.metrics import confusion_matrix

from motionsynth.core.skeleton import bone_lengths
from motionsynth.data.prepare import PreparedData
from motionsynth.evaluation import quality
from motionsynth.evaluation.classify import ClassifierConfig, Pool, Task, train_batched
from motionsynth.evaluation.metrics import frame_steps, joint_angles
from motionsynth.evaluation.recogniser import flat, recall_per_class
from motionsynth.generation import Synthesizer

# Real arm actions hardly ever skate (ratio ~0), so the skating ratio is taken as
# (generated + 0.01) / (real + 0.01): one skating frame pair in a hundred is the tolerance.
SKATING_EPSILON = 0.01


def action_index(prepared: PreparedData, index: np.ndarray) -> dict[str, np.ndarray]:
    actions = prepared.labels["action"][index]
    return {a: index[actions == a] for a in sorted(set(actions.tolist()))}


def rollout_seeds(index: np.ndarray, count: int) -> np.ndarray:
    """``count`` windows evenly spaced over ``index``."""
    return index[np.linspace(0, index.size - 1, min(count, index.size)).astype(int)]


def real_reference(prepared: PreparedData, test: np.ndarray, prior: int, future: int) -> dict:
    """Real held-out data's own values of every measure (the denominators of the ratios);
    ``prior`` and ``future``: the models' seed and chunk lengths."""
    out = {}
    rng = np.random.default_rng(0)
    for action, index in action_index(prepared, test).items():
        clips = prepared.windows[index].astype(np.float64)
        fps = prepared.fps[index]
        segments = flat(clips[:, prior:])
        half = len(segments) // 2
        order = rng.permutation(len(segments))
        out[action] = {
            "clips": int(len(index)),
            "fps_median": float(np.median(fps)),
            "acceleration_m_per_s2": quality.per_clip(quality.acceleration, clips, fps),
            "energy_m_per_s": quality.per_clip(quality.energy, clips, fps),
            "foot_skating_ratio": quality.per_clip(
                lambda c, f: quality.skating_ratio(c, f, prepared.skeleton), clips, fps
            ),
            "median_frame_step_m": float(np.median(frame_steps(clips))),
            "npss_real_vs_real": quality.npss(segments[order[:half]], segments[order[half:]]),
        }
        ground = quality.seed_ground(clips[:, :prior], prepared.skeleton)
        bend, lean = quality.posture_shares(clips[:, prior:], prepared.skeleton, ground)
        out[action].update(bend_share=bend, lean_share=lean)
        chunks = (clips.shape[1] - prior) // future  # a block of the chunk-locked share: one real continuation
        out[action].update(chunk_locked_chunks=None, chunk_locked_share=None)  # a block needs 2 chunks
        if chunks >= 2:
            share = quality.chunk_locked_share(joint_angles(clips[:, prior:], prepared.skeleton), future, chunks)
            out[action].update(chunk_locked_chunks=chunks, chunk_locked_share=share)
    return out


def classification_accuracy_score(
    synthesizer, prepared, train_index, real_clips, y, evaluator, classifier: ClassifierConfig, reference: dict
) -> dict:
    """Ravuri & Vinyals' score: classifiers trained only on clips generated from the training
    subjects' seeds (with their labels), tested on held-out real clips, over the accuracy of
    the same classifiers trained on the real clips (``reference``, :func:`real_trained`): one
    classifier per seed of the reference, the score the ratio of the mean accuracies (per
    action, of the mean recalls). One such classifier's accuracy moves by several hundredths
    with its seed alone (docs/evaluation.md), so a single one cannot separate two models."""
    from motionsynth.generation import generate_for_windows

    clips = flat(generate_for_windows(synthesizer, prepared, train_index, seed=7))
    labels = evaluator.labels(prepared.labels["action"][train_index])
    generated = trained_only_on(clips, labels, real_clips, y, evaluator.classes, classifier, reference["seeds"])
    own = _mean_scores(generated, y, evaluator.classes)
    pairs = zip(own["accuracy_per_classifier"], reference["accuracy_per_classifier"], strict=True)
    return {
        "accuracy": own["accuracy"],
        "real_trained_accuracy": reference["accuracy"],
        "score": own["accuracy"] / max(reference["accuracy"], 1e-12),
        "classifiers": len(generated),
        "accuracy_per_classifier": own["accuracy_per_classifier"],
        "score_per_classifier": [a / max(r, 1e-12) for a, r in pairs],
        "per_action": {c: own["recall"][c] / max(reference["recall"][c], 1e-12) for c in evaluator.classes},
        "per_action_recall": own["recall"],
        "confusion": mean_confusion(generated, y, evaluator.classes),
    }


def real_trained(
    real_train_clips, real_labels, real_clips, y, classes, classifier: ClassifierConfig, count: int
) -> dict:
    """The denominators of the classification accuracy score: ``count`` classifiers (seeds 0 to
    count - 1) trained on the real training clips, their mean accuracy and mean recall per
    class on the held-out real clips, and each one's accuracy."""
    seeds = list(range(count))
    predicted = trained_only_on(real_train_clips, real_labels, real_clips, y, classes, classifier, seeds)
    return {"seeds": seeds, **_mean_scores(predicted, y, classes)}


def _mean_scores(predicted: list[np.ndarray], y: np.ndarray, classes) -> dict:
    """Several classifiers' predictions of ``y``: the mean accuracy, each one's, and the mean
    recall per class."""
    accuracy = [float(np.mean(p == y)) for p in predicted]
    recall = [recall_per_class(p, y, classes) for p in predicted]
    return {
        "accuracy": float(np.mean(accuracy)),
        "accuracy_per_classifier": accuracy,
        "recall": {c: float(np.mean([r[c] for r in recall])) for c in classes},
    }


def mean_confusion(predicted: list[np.ndarray], y: np.ndarray, classes) -> dict[str, dict[str, float]]:
    """Several classifiers' predictions of ``y``: for each true class, the mean share of its
    clips predicted as each class (rows sum to 1)."""
    labels = np.arange(len(classes))
    confusion = np.mean([confusion_matrix(y, p, labels=labels, normalize="true") for p in predicted], axis=0)
    return {c: dict(zip(classes, map(float, row))) for c, row in zip(classes, confusion)}


def trained_only_on(clips, labels, real_clips, y, classes, classifier: ClassifierConfig, seeds) -> list[np.ndarray]:
    """Predictions for ``real_clips`` of one classifier per seed, each trained on the (N, T, C)
    ``clips`` with their ``labels`` only."""
    pool = Pool(np.concatenate([clips, real_clips]), np.concatenate([labels, y]), classes)
    train, test = np.arange(len(clips)), np.arange(len(clips), len(clips) + len(y))
    return train_batched(pool, [Task(f"trained-only-{s}", train, test, seed=s) for s in seeds], classifier)


def generated_only_predictions(clips, labels, real_clips, y, classes, classifier: ClassifierConfig) -> np.ndarray:
    """The predictions for ``real_clips`` of one classifier (seed 0) trained on the (N, T, C)
    generated ``clips`` with their ``labels`` only."""
    return trained_only_on(clips, labels, real_clips, y, classes, classifier, [0])[0]


def rollout_measures(
    synthesizer: Synthesizer, prepared: PreparedData, index: np.ndarray, seconds: float, samples: int, real: dict
) -> dict:
    """The long-horizon measures of ``samples`` rollouts of ``seconds`` from seeds among
    windows ``index`` (one action), against that action's real reference values."""
    seeds = rollout_seeds(index, samples)
    positions, fps = rollout_positions(synthesizer, prepared, seeds, seconds)
    c = synthesizer.config.model
    skeleton = prepared.skeleton
    seed_part = positions[:, : c.prior]
    reference = bone_lengths(seed_part, skeleton.bones).mean(axis=1)
    per_second = quality.bone_error_by_second(
        positions[:, c.prior :], reference, skeleton.bones, fps
    )  # generated frames
    second = max(1, int(round(fps)))
    early = positions[:, second : 5 * second]
    late = positions[:, -5 * second :]
    window = prepared.windows.shape[1] - c.prior
    ground = quality.seed_ground(seed_part, skeleton)
    # NPSS of the early and late segments against the real continuations, each spectrum once
    real_spectrum = quality.power_spectrum(flat(prepared.windows[index, c.prior :]))
    early_spectra = quality.clip_spectra(flat(quality.segments(positions, c.prior, 5 * second, window)))
    late_spectra = quality.clip_spectra(
        flat(quality.segments(positions, positions.shape[1] - 5 * second, positions.shape[1], window))
    )
    npss_early = quality.spectrum_distance(early_spectra.mean(axis=0), real_spectrum)
    npss_late = quality.spectrum_distance(late_spectra.mean(axis=0), real_spectrum)
    npss_interval = quality.npss_ratio_interval(early_spectra, late_spectra, real_spectrum, len(seeds))
    late_energy = quality.energy(late, fps)
    skating = quality.skating_ratio(positions[:, c.prior :], fps, skeleton, ground)
    last = 10 * second  # the last 10 s, in windows as long as a real continuation
    pieces = quality.segments(positions, max(c.prior, positions.shape[1] - last), positions.shape[1], window)
    bend, lean = quality.posture_shares(pieces, skeleton, np.tile(ground, len(pieces) // len(seeds)))
    finite = bool(np.isfinite(positions).all() and np.abs(positions).max() < 10.0)
    chunks = real["chunk_locked_chunks"]  # blocks as long as the real reference's (None: windows too short)
    generated = positions[:, c.prior :]
    locked = None
    if chunks is not None and generated.shape[1] >= chunks * c.future:
        locked = quality.chunk_locked_share(joint_angles(generated, skeleton), c.future, chunks)
    return {
        "samples": int(len(seeds)),
        "fps": fps,
        "frames": int(positions.shape[1]),
        "bone_error_1_5s": float(quality.bone_error_by_second(early, reference, skeleton.bones, fps).mean()),
        "bone_error_25_30s": float(quality.bone_error_by_second(late, reference, skeleton.bones, fps).mean()),
        "bone_error_max_per_second": float(per_second.max()),
        "acceleration_25_30s_over_real": quality.acceleration(late, fps) / real["acceleration_m_per_s2"],
        "energy_25_30s_over_real": late_energy / real["energy_m_per_s"],
        "energy_1_5s_over_real": quality.energy(early, fps) / real["energy_m_per_s"],
        "foot_skating": skating,
        "foot_skating_over_real": (skating + SKATING_EPSILON) / (real["foot_skating_ratio"] + SKATING_EPSILON),
        "npss_0_5s": npss_early,
        "npss_25_30s": npss_late,
        "npss_late_over_early": npss_late / max(npss_early, 1e-12),
        "npss_late_over_early_90": list(npss_interval),
        "seam_jump_over_real_step": quality.seam_ratio(positions, c.prior, c.future, real["median_frame_step_m"]),
        "chunk_locked_share": locked,
        "chunk_locked_over_real": None if locked is None else locked / max(real["chunk_locked_share"], 1e-12),
        "bend_share_20_30s": bend,
        "lean_share_20_30s": lean,
        "frozen": bool(late_energy < 0.1 * real["energy_m_per_s"]),
        "exploding": not finite,
    }


def rollout_positions(
    synthesizer: Synthesizer, prepared: PreparedData, seeds: np.ndarray, seconds: float
) -> tuple[np.ndarray, float]:
    """(N, T, J, 3) metres: ``seconds`` of motion (seed included) continuing the first P frames
    of windows ``seeds``, conditioned on their labels, at their median frame rate."""
    c = synthesizer.config.model
    spec = synthesizer.spec
    fps = float(np.median(prepared.fps[seeds]))
    frames = int(round(seconds * fps))
    steps = -(-(frames - c.prior) // c.future)
    prior = synthesizer.normaliser.transform(prepared.windows[seeds, : c.prior]).reshape(len(seeds), c.prior, -1)
    control = np.stack([spec.encode({f: str(prepared.labels[f][i]) for f in spec.fields}) for i in seeds])
    generated = synthesizer.continue_normalised(prior, control, steps, seed=0)
    sequences = np.concatenate([prior, generated], axis=1)[:, :frames]
    positions = synthesizer.normaliser.inverse(sequences).reshape(len(seeds), frames, -1, 3)
    return positions.astype(np.float64), fps
