"""The scoreboard's measures (docs/evaluation.md, "Scoreboard"): statistics without the
small-sample biases of the first evaluation, and the long-horizon measures of 30 s rollouts.

Positions are (N, T, J, 3) metres, Z up, in the canonical body frame.
"""

from __future__ import annotations

import numpy as np

from motionsynth.core.skeleton import BEND_HEIGHT, CONTACT_HEIGHT, bone_lengths
from motionsynth.evaluation.standard import fid


def pairs_without_replacement(count: int, pairs: int, rng: np.random.Generator) -> tuple[np.ndarray, np.ndarray]:
    """``pairs`` pairs of distinct items, no item used twice (fewer pairs if too few items)."""
    pairs = min(pairs, count // 2)
    chosen = rng.choice(count, size=2 * pairs, replace=False)
    return chosen[:pairs], chosen[pairs:]


def diversity(features: np.ndarray, pairs: int, rng: np.random.Generator) -> float:
    """Mean distance of random pairs of distinct feature vectors (no self-pairs)."""
    a, b = pairs_without_replacement(len(features), pairs, rng)
    return float(np.linalg.norm(features[a] - features[b], axis=-1).mean()) if len(a) else float("nan")


def multimodality(features: np.ndarray, labels: np.ndarray, pairs: int, rng: np.random.Generator) -> float:
    """Mean over classes of the mean distance of same-class pairs of distinct vectors."""
    values = []
    for c in np.unique(labels):
        members = np.flatnonzero(labels == c)
        a, b = pairs_without_replacement(len(members), pairs, rng)
        if len(a):
            values.append(np.linalg.norm(features[members[a]] - features[members[b]], axis=-1).mean())
    return float(np.mean(values)) if values else float("nan")


def split_fid(generated: np.ndarray, real: np.ndarray, rng: np.random.Generator) -> tuple[float, float, int]:
    """FID of generated vs real and its real-vs-real floor on sets of the same size.

    ``generated[i]`` continues the seed of ``real[i]``. The real clips are split at random into
    halves A and B; the floor is FID(A, B), the model's FID is FID(generated from A's seeds, B):
    both compare N/2 with N/2 disjoint clips, so the small-sample bias is the same in both.
    Returns (model FID, floor, clips per set)."""
    order = rng.permutation(len(real))
    half = len(order) // 2
    a, b = order[:half], order[half : 2 * half]
    return fid(generated[a], real[b]), fid(real[a], real[b]), half


def per_clip(function, clips: np.ndarray, fps: np.ndarray) -> float:
    """Mean of ``function(clip (1, T, J, 3), fps)`` over clips that may differ in frame rate."""
    return float(np.mean([function(clip[None], float(rate)) for clip, rate in zip(clips, fps, strict=True)]))


def acceleration(positions: np.ndarray, fps: float) -> float:
    """Mean joint acceleration magnitude (m/s^2), as human_dynamics' ``compute_accel`` in SI units."""
    a = np.diff(np.asarray(positions, np.float64), n=2, axis=1) * fps**2
    return float(np.linalg.norm(a, axis=-1).mean())


def energy(positions: np.ndarray, fps: float) -> float:
    """Mean joint speed (m/s)."""
    v = np.diff(np.asarray(positions, np.float64), axis=1) * fps
    return float(np.linalg.norm(v, axis=-1).mean())


def skating_ratio(
    positions: np.ndarray,
    fps: float,
    skeleton,
    ground: np.ndarray | None = None,
    height: float = CONTACT_HEIGHT,
    speed: float = 0.5,
) -> float:
    """GMD's foot-skating ratio adapted to our data: the share of frame pairs in which an ankle
    is within ``height`` of the ground in both frames and moves horizontally faster than
    ``speed`` m/s. GMD reads the foot height directly (Y up, 20 fps); our joints are ankles,
    not soles, so 'ground' is each motion's lowest ankle height (or ``ground`` (N,), e.g. of
    the real seed, so a sinking figure cannot define its own floor), Z is up, and speeds use
    the motion's frame rate."""
    p = np.asarray(positions, np.float64)
    feet = p[:, :, skeleton.ankles]  # (N, T, 2, 3)
    floor = feet[..., 2].min(axis=(1, 2)) if ground is None else np.asarray(ground, np.float64)
    low = feet[..., 2] - floor[:, None, None] < height  # (N, T, 2)
    contact = low[:, 1:] & low[:, :-1]
    moving = np.linalg.norm(np.diff(feet[..., :2], axis=1), axis=-1) * fps > speed
    return float(np.mean(contact & moving))


def clip_spectra(clips: np.ndarray) -> np.ndarray:
    """(N, T, D) -> (N, F, D): each clip's power per dimension (its mean removed)."""
    x = np.asarray(clips, np.float64)
    x = x - x.mean(axis=1, keepdims=True)
    return np.abs(np.fft.rfft(x, axis=1)) ** 2


def power_spectrum(clips: np.ndarray) -> np.ndarray:
    """(N, T, D) -> (F, D) mean power over clips of each dimension (DC removed)."""
    return clip_spectra(clips).mean(axis=0)


def spectrum_distance(generated: np.ndarray, real: np.ndarray) -> float:
    """NPSS between two mean power spectra (F, D) as ``power_spectrum`` gives them."""
    g_norm = generated / np.maximum(generated.sum(axis=0, keepdims=True), 1e-12)
    r_norm = real / np.maximum(real.sum(axis=0, keepdims=True), 1e-12)
    emd = np.abs(np.cumsum(g_norm, axis=0) - np.cumsum(r_norm, axis=0)).sum(axis=0)  # (D,)
    weights = real.sum(axis=0) / max(real.sum(), 1e-12)
    return float((emd * weights).sum())


def npss(generated: np.ndarray, real: np.ndarray) -> float:
    """Normalised power-spectrum similarity (LaFAN1's ``fast_npss``) between two sets of clips
    (N, T, D) of the same length: per dimension the earth mover's distance between the
    normalised cumulative power spectra, averaged with weights of the real power. Set-level
    mean spectra, so no frame alignment is needed. 0 = the same spectrum."""
    return spectrum_distance(power_spectrum(generated), power_spectrum(real))


def npss_ratio_interval(
    early: np.ndarray, late: np.ndarray, reference: np.ndarray, rollouts: int, rounds: int = 1000, seed: int = 0
) -> tuple[float, float]:
    """The 5th and 95th percentiles of NPSS(late) / NPSS(early) against the real spectrum
    ``reference`` (``power_spectrum`` of the real clips) when the ``rollouts`` rollouts the
    clips come from are drawn again with replacement (a bootstrap): how far the ratio of one
    set of rollouts could move by the luck of its draw. ``early`` and ``late`` are the
    ``clip_spectra`` of ``segments``' clips, rollout ``i``'s at rows i, i + rollouts, ..."""
    random = np.random.default_rng(seed)

    def drawn(spectra, pick):  # the NPSS of the segments of the rollouts drawn
        rows = (pick[None, :] + rollouts * np.arange(len(spectra) // rollouts)[:, None]).ravel()
        return spectrum_distance(spectra[rows].mean(axis=0), reference)

    ratios = []
    for _ in range(rounds):
        pick = random.integers(0, rollouts, rollouts)
        ratios.append(drawn(late, pick) / max(drawn(early, pick), 1e-12))
    low, high = np.percentile(ratios, [5, 95])
    return float(low), float(high)


def segments(positions: np.ndarray, start: int, stop: int, length: int) -> np.ndarray:
    """Non-overlapping clips of ``length`` frames within frames [start, stop) of (N, T, ...)."""
    starts = range(start, max(start, min(stop, positions.shape[1]) - length + 1), length)
    pieces = [positions[:, s : s + length] for s in starts]
    return np.concatenate(pieces) if pieces else positions[:, :0]


def seam_ratio(positions: np.ndarray, prior: int, future: int, real_step: float) -> float:
    """Mean joint displacement across every seam (seed -> first chunk, chunk -> chunk) over the
    real median frame step: 1 is a seam like any real frame."""
    p = np.asarray(positions, np.float64)
    seams = np.arange(prior, p.shape[1], future)
    jumps = np.linalg.norm(p[:, seams] - p[:, seams - 1], axis=-1).mean(axis=-1)
    return float(jumps.mean() / real_step)


def chunk_locked_share(series: np.ndarray, chunk: int, chunks: int) -> float:
    """How much of a motion repeats with the generator's chunk period. ``series`` (N, T, D)
    (joint angles, say) is cut into blocks of ``chunks`` x ``chunk`` frames from its start; in
    each block the variance over the chunk phase of the mean over the block's chunks is divided
    by the block's variance (both summed over D), then averaged over blocks and motions. Real
    clips cut the same way score what chance and their own rhythm give; a pattern repeated in
    every chunk scores up to 1; a frozen motion scores 0."""
    x = np.asarray(series, np.float64)
    size = chunk * chunks
    blocks = x.shape[1] // size
    if blocks == 0 or chunks < 2:
        raise ValueError(f"chunk-locked share needs at least {size} frames and 2 chunks, got {x.shape[1]} and {chunks}")
    x = x[:, : blocks * size].reshape(x.shape[0], blocks, chunks, chunk, -1)
    locked = x.mean(axis=2).var(axis=2).sum(axis=-1)  # (N, blocks)
    total = x.reshape(x.shape[0], blocks, size, -1).var(axis=2).sum(axis=-1)
    return float(np.mean(locked / np.maximum(total, 1e-12)))


LEAN_DEG = 30.0  # degrees: the trunk (pelvis to neck) this far from vertical is a lean
POSTURE_JOINTS = ("left_wrist", "right_wrist", "pelvis", "neck")


def seed_ground(seeds: np.ndarray, skeleton) -> np.ndarray:
    """(N, P, J, 3) seed frames -> (N,) each seed's lowest ankle height: the ground its
    continuation is measured against, so that a sinking figure cannot define its own floor."""
    return np.asarray(seeds)[:, :, skeleton.ankles, 2].min(axis=(1, 2))


def postures(positions: np.ndarray, skeleton, ground: np.ndarray) -> dict[str, np.ndarray] | None:
    """Per clip of (N, T, J, 3): the larger wrist's extent (the diagonal of the box its path fills,
    m), the trunk's largest lean from vertical (degrees), and whether the lower wrist comes
    within ``BEND_HEIGHT`` of ``ground`` (N,) (the seed's lowest ankle, say). None for a skeleton
    without wrists, pelvis and neck."""
    if not all(n in skeleton.joint_names for n in POSTURE_JOINTS):
        return None
    left, right, pelvis, neck = (skeleton.joint_names.index(n) for n in POSTURE_JOINTS)
    p = np.asarray(positions, np.float64)
    paths = p[:, :, [left, right]]
    trunk = p[:, :, neck] - p[:, :, pelvis]
    upright = np.clip(trunk[..., 2] / np.maximum(np.linalg.norm(trunk, axis=-1), 1e-12), -1, 1)
    return {
        "extent": np.linalg.norm(paths.max(axis=1) - paths.min(axis=1), axis=-1).max(axis=1),
        "lean": np.degrees(np.arccos(upright)).max(axis=1),
        "bend": paths[..., 2].min(axis=(1, 2)) - ground < BEND_HEIGHT,
    }


def posture_shares(positions: np.ndarray, skeleton, ground: np.ndarray) -> tuple[float | None, float | None]:
    """The share of clips that bend and the share whose trunk leans past ``LEAN_DEG`` (``postures``)."""
    if not np.size(positions):
        return None, None
    p = postures(positions, skeleton, ground)
    if p is None:
        return None, None
    return float(p["bend"].mean()), float((p["lean"] > LEAN_DEG).mean())


def bone_error_by_second(positions: np.ndarray, reference: np.ndarray, bones, fps: float) -> np.ndarray:
    """(seconds,) mean |length - reference| / reference over motions, bones and each second's
    frames; ``reference`` (N, S) per motion (e.g. its seed's mean bone lengths)."""
    step = max(1, int(round(fps)))
    lengths = bone_lengths(np.asarray(positions, np.float64), bones)
    error = np.abs(lengths - reference[:, None]) / reference[:, None]
    return np.array([error[:, s : s + step].mean() for s in range(0, lengths.shape[1] - step + 1, step)])


def interval(values) -> dict:
    """Mean and 1.96 * std (ddof 1) / sqrt(n) of repeated measurements."""
    v = np.asarray(values, np.float64)
    ci = float(1.96 * v.std(ddof=1) / np.sqrt(len(v))) if len(v) > 1 else 0.0
    return {"mean": float(v.mean()), "ci95": ci, "n": len(v)}


def set_statistics(sample, real: np.ndarray, y: np.ndarray, classes, repetitions: int) -> dict:
    """FID against its same-size real-vs-real floor, recognition accuracy, diversity and
    multimodality (pairs without replacement), each over ``repetitions`` new splits and pairs.

    ``sample(rep)`` -> (features (N, D), predicted (N,)) of a generated set whose clip i
    continues the seed of real clip i (the same set every time for a deterministic model);
    ``real`` (N, D) are the real clips' features, ``y`` (N,) their class indices. Per-class FID
    is given for classes with at least 8 clips."""
    runs: dict[str, list] = {"fid": [], "fid_floor": [], "accuracy": [], "diversity": [], "diversity_real": [],
                             "multimodality": [], "multimodality_real": []}  # fmt: skip
    per_class: dict[str, dict[str, list]] = {c: {"fid": [], "fid_floor": []} for c in classes}
    size = 0
    for rep in range(repetitions):
        rng = np.random.default_rng(rep)
        g, predicted = sample(rep)
        model, floor, size = split_fid(g, real, rng)
        runs["fid"].append(model)
        runs["fid_floor"].append(floor)
        runs["accuracy"].append(float(np.mean(predicted == y)))
        runs["diversity"].append(diversity(g, 200, rng))
        runs["diversity_real"].append(diversity(real, 200, rng))
        runs["multimodality"].append(multimodality(g, y, 20, rng))
        runs["multimodality_real"].append(multimodality(real, y, 20, rng))
        for i, c in enumerate(classes):
            members = np.flatnonzero(y == i)
            if len(members) >= 8:
                model, floor, _ = split_fid(g[members], real[members], rng)
                per_class[c]["fid"].append(model)
                per_class[c]["fid_floor"].append(floor)
    out = {k: interval(v) for k, v in runs.items()}
    out["fid_over_floor"] = out["fid"]["mean"] / max(out["fid_floor"]["mean"], 1e-12)
    out["diversity_over_real"] = out["diversity"]["mean"] / out["diversity_real"]["mean"]
    out["multimodality_over_real"] = out["multimodality"]["mean"] / out["multimodality_real"]["mean"]
    out["recognition_accuracy"] = out["accuracy"]["mean"]
    out["fid_set_size"] = size
    out["clips"] = int(len(real))
    out["repetitions"] = repetitions
    out["per_action"] = {
        c: {"fid": interval(v["fid"]), "fid_floor": interval(v["fid_floor"]),
            "fid_over_floor": float(np.mean(v["fid"]) / max(np.mean(v["fid_floor"]), 1e-12))}
        for c, v in per_class.items() if v["fid"]
    }  # fmt: skip
    return out
