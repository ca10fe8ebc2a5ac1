"""Where a model's classification accuracy score (CAS) is lost, from a `motionsynth compare` folder.

For one model of the folder, with the scoreboard's own evaluator (cached) and classifier:
- the CAS classifier (trained on clips generated from the training subjects' seeds) and its
  confusion on the held-out real clips, beside the evaluator's accuracy on generated clips;
- the same classifier trained on the generated clips with the library's marker noise added
  (2 mm per coordinate, smoothed over 3 frames, as `data/synthetic/library.py` draws it);
- its recall, and the evaluator's, on held-out real clips in three bands of mean joint speed;
- how far other noise moves the continuation of one seed (millimetres per coordinate, and in
  the evaluator's features against the distance between the continuations of two seeds of the
  same action): does the generator use its noise? (``--noise-only`` stops there);
- the spread of mean joint speed of the generated and the real continuations, per action, and
  how far a continuation's speed follows its seed's;
- per action: how far the wrists reach over a continuation (the diagonal of the box either
  wrist's path fills, the larger), generated against real, how far the trunk leans, and how
  often the lower wrist comes within 0.6 m of the ground (a bend), also after a seed that bends;
- per action and affect: the CAS classifier's recall on held-out real clips, and the mean
  joint speed of the generated and the real continuations (does the motion follow its affect?).

    python benchmarks/bench_cas_gap.py DIR [--model improved] [--noise-only]
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

import numpy as np
from scipy.ndimage import uniform_filter1d

from motionsynth.data.prepare import load_prepared
from motionsynth.data.synthetic.library import NOISE_M, cache_dir
from motionsynth.evaluation import quality
from motionsynth.evaluation.recogniser import evaluator_of, flat
from motionsynth.evaluation.scoreboard import generated_only_predictions
from motionsynth.generation import Synthesizer
from motionsynth.generation.synthesizer import generate_for_windows
from motionsynth.workflows.compare import presets


def speed(clips: np.ndarray, fps: np.ndarray) -> np.ndarray:
    """(N, T, J, 3) metres -> (N,) mean joint speed (m/s), the scoreboard's energy of each clip."""
    return np.array([quality.energy(clip[None], float(rate)) for clip, rate in zip(clips, fps, strict=True)])


def distance(f: np.ndarray, g: np.ndarray) -> float:
    """Mean Euclidean distance between the rows of two feature arrays."""
    return float(np.linalg.norm(f - g, axis=1).mean())


def noise_use(actions: np.ndarray, features: np.ndarray, again: np.ndarray, real_features: np.ndarray) -> None:
    """How far other noise moves a continuation of one seed (``features`` against ``again``,
    the same seeds' continuations with other noise), against how far apart the continuations
    of two seeds of one action are (evaluator features, mean distance)."""
    rng = np.random.default_rng(0)
    print("evaluator-feature distance, same seed with other noise | other seed of the action, generated (real):")
    for a in sorted(set(actions)):
        m = np.flatnonzero(actions == a)
        other = rng.permutation(m)
        print(
            f"  {a}: {distance(features[m], again[m]):.2f} | {distance(features[m], features[other]):.2f} "
            f"({distance(real_features[m], real_features[other]):.2f}); "
            f"generated vs the seed's real continuation {distance(features[m], real_features[m]):.2f}"
        )


def compare_folder(folder: Path, model: str):
    """A finished compare folder's preset, prepared data, the model's run, its synthesizer (latest
    checkpoint) and the scoreboard's evaluator (cached)."""
    board = json.loads((folder / "scoreboard.json").read_text())
    p = presets()[board["preset"]["name"]]
    data_path = Path(board["data"]["source"])
    prepared = load_prepared(data_path if (data_path / "manifest.json").is_file() else folder / "prepared")
    run = folder / board["runs"][model]
    synthesizer = Synthesizer.from_run(run)
    test, train = prepared.select("test"), prepared.select("train")
    evaluator = evaluator_of(prepared, train, test, "action", synthesizer.config.model.prior, p.classifier, cache_dir())
    return p, prepared, run, synthesizer, evaluator


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("folder", type=Path, help="a finished `motionsynth compare --out` folder")
    parser.add_argument("--model", default="improved", help="the model's name in that folder")
    parser.add_argument("--noise-only", action="store_true", help="stop after the noise use")
    args = parser.parse_args()
    p, prepared, _, synthesizer, evaluator = compare_folder(args.folder, args.model)
    prior = synthesizer.config.model.prior
    test, train = prepared.select("test"), prepared.select("train")
    real = prepared.windows[test, prior:]
    y = evaluator.labels(prepared.labels["action"][test])
    first, second = (generate_for_windows(synthesizer, prepared, test, seed=s) for s in (0, 1))
    features, on_generated = evaluator.features(flat(first))
    print(
        f"evaluator on held-out real clips {evaluator.accuracy:.3f}, on generated ones {np.mean(on_generated == y):.3f}"
    )
    real_features, by_evaluator = evaluator.features(flat(real))
    again = evaluator.features(flat(second))[0]
    print(
        f"mean distance per coordinate, same seed with other noise {1000 * np.abs(first - second).mean():.1f} mm, "
        f"generated vs the seed's real continuation {1000 * np.abs(first - real).mean():.1f} mm"
    )
    noise_use(prepared.labels["action"][test], features, again, real_features)
    if args.noise_only:
        return
    generated = generate_for_windows(synthesizer, prepared, train, seed=7)  # as the scoreboard's CAS
    labels = evaluator.labels(prepared.labels["action"][train])
    classes = evaluator.classes

    def trained_on(clips: np.ndarray) -> np.ndarray:
        return generated_only_predictions(flat(clips), labels, flat(real), y, classes, p.classifier)

    predicted = trained_on(generated)
    print(
        f"CAS {np.mean(predicted == y) / evaluator.accuracy:.3f}; confusion (rows real, columns predicted, {classes}):"
    )
    print(np.array([[np.sum((y == i) & (predicted == j)) for j in range(len(classes))] for i in range(len(classes))]))
    noise = uniform_filter1d(np.random.default_rng(0).normal(0, NOISE_M * np.sqrt(3), generated.shape), 3, axis=1)
    noisy = trained_on(generated + noise.astype(np.float32))
    print(
        f"CAS with {NOISE_M * 1000:g} mm marker noise on the generated clips: {np.mean(noisy == y) / evaluator.accuracy:.3f}"
    )
    real_speed = speed(real, prepared.fps[test])
    edges = np.percentile(real_speed, [100 / 3, 200 / 3])
    band = np.digitize(real_speed, edges)
    print(f"recall by speed band (edges {edges[0]:.3f}, {edges[1]:.3f} m/s), generated-trained (real-trained):")
    for k, c in enumerate(classes):
        cells = [
            f"{np.mean(predicted[m] == k):.2f} ({np.mean(by_evaluator[m] == k):.2f}, n {m.sum()})"
            for m in ((y == k) & (band == b) for b in range(3))
            if m.any()
        ]
        print(f"  {c}: " + " / ".join(cells))
    actions = prepared.labels["action"][train]
    fps = prepared.fps[train]
    g, r = speed(generated, fps), speed(prepared.windows[train, prior:], fps)
    q = [10, 25, 50, 75, 90]
    print(f"mean joint speed, m/s, percentiles {q}, generated | real continuations of the training windows:")
    for a in classes:
        m = actions == a
        print(f"  {a}: {np.round(np.percentile(g[m], q), 3)} | {np.round(np.percentile(r[m], q), 3)}")
    arms = actions != "walk"
    seed_speed = speed(prepared.windows[train, :prior], fps)
    print(
        f"correlation of a real continuation's speed with its seed's {np.corrcoef(r[arms], seed_speed[arms])[0, 1]:.2f}, "
        f"with the generated continuation's {np.corrcoef(r[arms], g[arms])[0, 1]:.2f} (arm actions)"
    )
    reach(prepared, train, generated, classes, q)
    by_affect(prepared, test, train, predicted, y, classes, g, r)


def reach(prepared, train, generated, classes, q) -> None:
    """Per action, percentiles ``q`` of each continuation's wrist extent and trunk lean, and the
    share of continuations that bend (all, and after a seed that already bends), generated
    (real) continuations of the training windows."""
    whole = prepared.windows[train].reshape(len(train), -1, *generated.shape[2:])
    seeds = whole[:, : whole.shape[1] - generated.shape[1]]
    skeleton = prepared.skeleton
    ground = quality.seed_ground(seeds, skeleton)
    g, r = quality.postures(generated, skeleton, ground), quality.postures(whole[:, seeds.shape[1] :], skeleton, ground)
    bent_seed = quality.postures(seeds, skeleton, ground)["bend"]
    actions = prepared.labels["action"][train]
    print(
        f"wrist extent, m | trunk lean, degrees; percentiles {q} | share that bends (after a bent seed), "
        "generated (real) continuations:"
    )
    for a in classes:
        m = actions == a
        extents = f"{np.round(np.percentile(g['extent'][m], q), 2)} ({np.round(np.percentile(r['extent'][m], q), 2)})"
        leans = f"{np.round(np.percentile(g['lean'][m], q), 0)} ({np.round(np.percentile(r['lean'][m], q), 0)})"
        after = m & bent_seed
        bends = f"{g['bend'][m].mean():.3f} ({r['bend'][m].mean():.3f})"
        if after.any():
            bends += (
                f", after a bent seed {g['bend'][after].mean():.2f} ({r['bend'][after].mean():.2f}, n {after.sum()})"
            )
        print(f"  {a}: {extents} | {leans} | {bends}")


def by_affect(prepared, test, train, predicted, y, classes, generated_speed, real_speed) -> None:
    """Per action and affect: recall of the CAS classifier on held-out real clips, and the
    median speed (m/s) of the generated and the real continuations of the training windows."""
    if "affect" not in prepared.labels or len(set(prepared.labels["affect"].tolist())) < 2:
        return
    affects = sorted(set(prepared.labels["affect"].tolist()))
    test_affect, train_affect = prepared.labels["affect"][test], prepared.labels["affect"][train]
    actions = prepared.labels["action"][train]
    print(f"per affect ({', '.join(affects)}): CAS recall on held-out real | median speed m/s, generated (real):")
    for k, c in enumerate(classes):
        recall = [
            f"{np.mean(predicted[m] == k):.2f}" if m.any() else "-"
            for m in ((y == k) & (test_affect == a) for a in affects)
        ]
        speeds = [
            f"{np.median(generated_speed[m]):.3f} ({np.median(real_speed[m]):.3f})" if m.any() else "-"
            for m in ((actions == c) & (train_affect == a) for a in affects)
        ]
        print(f"  {c}: {' / '.join(recall)} | {' / '.join(speeds)}")


if __name__ == "__main__":
    main()
