"""Known answers for every evaluation metric, the protocols' statistics and the batched trainer."""

import numpy as np
import pytest

from motionsynth import BML15
from motionsynth.core.skeleton import Skeleton, bone_lengths, set_bone_lengths
from motionsynth.evaluation import metrics, quality, standard
from motionsynth.evaluation.classify import ClassifierConfig, Pool, Task, train_batched, train_sequential
from motionsynth.evaluation.protocols import (
    check_leakage,
    f1_per_class,
    kfold,
    loso,
    scarce,
    summarise,
    wilcoxon,
)

# An "arm": shoulder (root) - elbow - wrist, so one angle, at the elbow.
ARM = Skeleton(name="arm", joint_names=("shoulder", "elbow", "wrist"), parents=(-1, 0, 1), mirror=(0, 1, 2))


def arm(angle_deg: float, upper: float = 0.3, lower: float = 0.25) -> np.ndarray:
    a = np.radians(angle_deg)
    elbow = np.array([upper, 0, 0])
    wrist = elbow + lower * np.array([-np.cos(a), np.sin(a), 0])  # angle at the elbow = a
    return np.stack([np.zeros(3), elbow, wrist])


def test_joint_angles_known_answers_and_invariance():
    assert metrics.angle_triplets(ARM) == [(0, 1, 2)]
    for angle in (30.0, 90.0, 150.0):
        assert metrics.joint_angles(arm(angle), ARM)[0] == pytest.approx(angle)
    rotated = arm(70.0) @ np.array([[0, -1, 0], [1, 0, 0], [0, 0, 1.0]]).T * 2.5 + 4.0
    assert metrics.joint_angles(rotated, ARM)[0] == pytest.approx(70.0)  # scale, rotation, translation
    # BML15: elbows, knees, shoulders, hips and around the neck
    assert len(metrics.angle_triplets(BML15)) == sum(
        n * (n - 1) // 2 for n in np.bincount(np.ravel([b for b in BML15.bones]))
    )


def test_angle_curves_and_position_error():
    generated = np.stack([np.stack([arm(90), arm(100)])])  # (1, 2 frames, 3, 3)
    truth = np.stack([np.stack([arm(90), arm(80)])])
    np.testing.assert_allclose(metrics.mean_angle_curve(generated, ARM), [90, 100])
    np.testing.assert_allclose(metrics.angle_error_curve(generated, truth, ARM), [0, 20], atol=1e-9)
    shifted = truth + np.array([0.0, 0.0, 0.1])
    np.testing.assert_allclose(metrics.position_error_curve(shifted, truth), [0.1, 0.1])


def test_energy_jitter_and_constant_motion():
    t = np.arange(10) / 10.0
    steady = np.zeros((1, 10, 3, 3))
    steady[..., 0] = 2.0 * t[None, :, None]  # every joint moves at 2 m/s
    np.testing.assert_allclose(metrics.motion_energy(steady, 10.0), np.full(9, 2.0))
    j = metrics.jitter(steady, 10.0)
    assert j["acceleration_m_per_s2"] == pytest.approx(0, abs=1e-9) and j["jerk_m_per_s3"] == pytest.approx(0, abs=1e-6)
    accelerating = np.zeros((1, 10, 3, 3))
    accelerating[..., 0] = 0.5 * 3.0 * t[None, :, None] ** 2  # 3 m/s^2
    j = metrics.jitter(accelerating, 10.0)
    assert j["acceleration_m_per_s2"] == pytest.approx(3.0) and j["jerk_m_per_s3"] == pytest.approx(0, abs=1e-6)
    assert metrics.motion_energy(np.ones((2, 5, 3, 3)), 30.0).max() == 0.0  # a frozen pose


def test_foot_skating_planted_and_sliding():
    frames, fps = 20, 20.0
    p = np.zeros((1, frames, BML15.num_joints, 3))
    p[..., 2] = 1.0  # everything high ...
    left, right = BML15.index("left_ankle"), BML15.index("right_ankle")
    p[:, :, left, 2] = 0.08  # ... the left ankle on the ground, still
    p[:, :, right, 2] = 0.5  # the right ankle in the air, moving fast (not in contact: ignored)
    p[:, :, right, 0] = np.arange(frames) * 0.3
    assert metrics.foot_skating(p, fps, BML15) == 0.0
    p[:, :, left, 0] = np.arange(frames) / fps  # now the planted foot slides at 1 m/s
    assert metrics.foot_skating(p, fps, BML15) == pytest.approx(1.0)


def test_bone_error_against_the_seed_and_set_bone_lengths():
    seed = np.stack([arm(90)] * 3)[None]
    generated = np.stack([arm(90, upper=0.33), arm(90, upper=0.27)])[None]  # upper arm +-10 %
    assert metrics.bone_error_vs_seed(generated, seed, ARM) == pytest.approx(0.05)  # 10 % on one of two bones
    fixed = set_bone_lengths(generated, ARM, np.array([0.3, 0.25]))
    np.testing.assert_allclose(bone_lengths(fixed, ARM.bones), [[[0.3, 0.25]] * 2])
    np.testing.assert_allclose(metrics.joint_angles(fixed, ARM), metrics.joint_angles(generated, ARM))
    assert set(metrics.motion_metrics(generated, generated, seed, ARM, 30.0)) == set(metrics.REGISTRY)


def test_fid_diversity_multimodality_known_answers():
    rng = np.random.default_rng(0)
    a = rng.normal(size=(4000, 3))
    assert standard.fid(a, a) == pytest.approx(0, abs=1e-6)
    assert standard.fid(a, a + np.array([3.0, 0, 0])) == pytest.approx(9.0, rel=1e-6)  # |mu1 - mu2|^2
    # equal means, covariances I and 4I in 3-D: tr(I + 4I - 2 * 2I) = 3
    assert standard.frechet(np.zeros(3), np.eye(3), np.zeros(3), 4 * np.eye(3)) == pytest.approx(3.0)
    # tiny but well-conditioned covariances are not regularised: 1e-6 on the diagonal would give 6.6e-10
    assert standard.frechet(np.zeros(3), 1e-8 * np.eye(3), np.zeros(3), 4e-8 * np.eye(3)) == pytest.approx(3e-8)
    singular = np.diag([1.0, 1.0, 0.0])  # a feature that never varies: regularised, finite
    assert standard.frechet(np.zeros(3), singular, np.zeros(3), 4 * singular) == pytest.approx(2.0, abs=1e-3)
    ci = quality.interval([1.0, 2.0, 3.0, 4.0])
    assert ci["mean"] == 2.5 and ci["ci95"] == pytest.approx(1.96 * np.std([1, 2, 3, 4], ddof=1) / 2)


def test_protocol_statistics():
    np.testing.assert_allclose(f1_per_class(np.array([0, 0, 1, 1]), np.array([0, 1, 1, 1]), 3), [2 / 3, 0.8, 0.0])
    s = summarise([np.array([0.9, 0.5]), np.array([0.7, 0.5])])
    np.testing.assert_allclose(s["mean"], [80, 50])
    np.testing.assert_allclose(s["std"], [np.std([90, 70], ddof=1), 0])
    better = wilcoxon([0.5] * 12, [0.5 + 0.01 * (i + 1) for i in range(12)])
    assert better["p"] < 0.001 and better["mean_difference"] > 0
    assert wilcoxon([0.3, 0.4], [0.3, 0.4])["p"] == 1.0
    labels = np.array(["a"] * 50 + ["b"] * 10)
    few = scarce(np.arange(60), labels, 0.1, seed=0)
    assert (labels[few] == "a").sum() == 5 and (labels[few] == "b").sum() == 1


def test_generator_folds_never_hold_a_test_fold():
    subjects = np.repeat([f"s{i}" for i in range(7)], 12)
    labels = np.tile(["knock", "lift", "throw", "walk"], 21)
    recordings = np.array([f"{s}/{a}" for s, a in zip(subjects, labels, strict=True)])  # 3 windows each
    for strict in (False, True):
        folds, held = loso(subjects, 3, 0, strict)
        check_leakage(folds, held, recordings)
        assert len(held) == (7 if strict else 3) and len(folds) == 7
        for fold in folds:
            assert set(subjects[fold.test]) == {fold.name}
            assert fold.name in set(subjects[held[fold.generator]])
        folds, held = kfold(labels, recordings, 4, 2, 0, strict)
        check_leakage(folds, held, recordings)
        assert len(held) == (4 if strict else 2)
        for fold in folds:  # whole recordings on each side
            assert not set(recordings[fold.train]) & set(recordings[fold.test])
    folds, held = loso(subjects, 3)
    held[folds[0].generator] = held[folds[0].generator][:-1]  # the generator saw one window of a test recording
    with pytest.raises(Exception, match="trained on 1 of its test recordings"):
        check_leakage(folds, held, recordings)
    folds, held = kfold(labels, recordings, 4, 2)
    mixed = recordings.copy()
    mixed[folds[0].train[0]] = recordings[folds[0].test[0]]  # one recording on both sides of fold 0
    with pytest.raises(Exception, match="train and test share 1 recordings"):
        check_leakage(folds, held, mixed)


def toy_pool(n=600, seed=0, noise=0.5):
    rng = np.random.default_rng(seed)
    y = rng.integers(0, 3, n)
    t = np.linspace(0, 4, 40)
    x = np.sin(t[None, :, None] * (1 + y[:, None, None])) + rng.normal(0, noise, (n, 40, 6))
    return Pool(x.astype(np.float32), y, ("a", "b", "c")), rng.integers(0, 6, n)


def test_batched_training_equals_one_by_one():
    # noisy enough that predictions depend on every detail: other minibatches or initial weights
    # change 13-77 % of them (measured), while the batched and sequential computations agree
    pool, groups = toy_pool(noise=2.0)
    tasks = [Task(f"g{g}", np.flatnonzero(groups != g), np.flatnonzero(groups == g), 100 + g) for g in range(6)]
    config = ClassifierConfig(steps=60, batch_size=16, lr=0.01, hidden=8, features=8, chunk=4)  # two chunks
    batched = train_batched(pool, tasks, config)
    sequential = train_sequential(pool, tasks, config)
    y = pool.labels.numpy()
    for task, a, b in zip(tasks, batched, sequential, strict=True):
        # the same computation up to the order of floating-point sums: the same predictions
        assert (a == b).mean() >= 0.99, (task.name, (a == b).mean())
    accuracy = np.mean([(a == y[t.test]).mean() for t, a in zip(tasks, batched, strict=True)])
    assert accuracy > 0.6, accuracy  # they learned something: chance is 1/3
    # a model's result does not depend on which others share its batch
    alone = train_batched(pool, tasks[3:4], config)
    assert (alone[0] == batched[3]).mean() > 0.98


def test_digest_changes_with_any_input():
    key = standard.digest({"w": np.ones(3)}, np.zeros(2), "clips")
    assert standard.digest({"w": np.ones(3)}, np.zeros(2), "clips") == key
    assert standard.digest({"w": np.ones(3) * 2}, np.zeros(2), "clips") != key  # other weights, other entry
    assert standard.digest({"w": np.ones(3)}, np.zeros(2, np.float32), "clips") != key  # other dtype
