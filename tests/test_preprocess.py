import warnings

import numpy as np
import pytest

import motionsynth
from motionsynth import BML15, DataError, LabelError
from motionsynth.data.augment import mirror
from motionsynth.data.dataset import ControlSpec, PairDataset
from motionsynth.data.gait import bone_lengths
from motionsynth.data.normalise import Normaliser
from motionsynth.data.preprocess import canonicalise, facing, fill_missing, resample
from motionsynth.data.segment import _foot_forward, gait_cycles, heel_strikes, stride_period, windows
from motionsynth.data.splits import holdout_subjects, leave_one_subject_out, stratified_group_kfold, subject_groups
from tests.helpers import recording


def rigidly_moved(motion, angle=1.1, shift=(3.0, -2.0)):
    c, s = np.cos(angle), np.sin(angle)
    p = motion.positions.astype(np.float64)
    x, y = c * p[..., 0] - s * p[..., 1] + shift[0], s * p[..., 0] + c * p[..., 1] + shift[1]
    return motion.with_positions(np.stack([x, y, p[..., 2]], -1))


def test_fill_missing_interpolates_zero_markers():
    walk = recording()
    p = walk.positions.copy()
    p[10:13, 4] = 0.0
    filled = fill_missing(walk.with_positions(p, gaps=None))
    assert filled.gap_count == 3
    expected = walk.positions[9, 4] + (walk.positions[13, 4] - walk.positions[9, 4]) * 2 / 4
    np.testing.assert_allclose(filled.positions[11, 4], expected, atol=1e-6)


def test_canonicalise_removes_global_displacement_and_rotation():
    walk = recording()
    a = canonicalise(walk).positions
    b = canonicalise(rigidly_moved(walk)).positions
    np.testing.assert_allclose(a, b, atol=1e-4)
    np.testing.assert_allclose(a[:, BML15.index("pelvis"), :2], 0.0, atol=1e-5)
    assert facing(canonicalise(walk), smoothing_s=0)[:, 0].mean() > 0.95  # faces +X
    np.testing.assert_allclose(a[..., 2], walk.positions[..., 2], atol=1e-6)  # height untouched


def test_sequence_mode_keeps_the_path():
    walk = recording()
    seq = canonicalise(rigidly_moved(walk), mode="sequence").positions
    pelvis = seq[:, BML15.index("pelvis"), :2]
    np.testing.assert_allclose(pelvis[0], 0.0, atol=1e-5)
    original = walk.positions[:, BML15.index("pelvis"), :2]
    np.testing.assert_allclose(np.linalg.norm(pelvis[-1]), np.linalg.norm(original[-1] - original[0]), atol=1e-4)
    with pytest.raises(DataError, match="valid modes"):
        canonicalise(walk, mode="window")


def test_resample_keeps_a_slow_sinusoid():
    t = np.arange(600) / 60.0
    p = np.zeros((600, 15, 3))
    p[..., 0] = np.sin(2 * np.pi * 1.0 * t)[:, None]
    p[..., 2] = 1.0
    m = motionsynth.Motion(p, 60.0, BML15)
    r = resample(m, 30.0)
    assert r.fps == 30.0 and r.num_frames == 300
    np.testing.assert_allclose(r.positions[20:-20, 0, 0], np.sin(2 * np.pi * np.arange(300)[20:-20] / 30.0), atol=2e-3)
    assert resample(r, 30.0) is r


def test_gait_cycles_of_the_real_walk_agree(real_ptd):
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        walk = motionsynth.load(real_ptd)
    period = stride_period(_foot_forward(walk, "left"), walk.fps)
    assert 1 / 0.95 < period < 1 / 0.75  # 0.8-0.9 Hz stride frequency (data README)
    for foot in ("left", "right"):
        cycles = gait_cycles(walk, foot)
        durations = np.array([c.metadata["cycle_frames"] for c in cycles]) / walk.fps
        assert durations.std() / durations.mean() < 0.15
        expected = walk.duration / period
        assert 0.75 * expected <= len(cycles) <= expected, (len(cycles), expected)
        assert all(c.num_frames == 125 for c in cycles)
        assert abs(cycles[0].fps - 125 / durations[0]) < 1e-6


def test_heel_strikes_of_a_synthetic_walk_match_its_tempo():
    walk = recording()
    strikes = heel_strikes(walk)
    period = np.median(np.diff(strikes)) / walk.fps
    assert 0.9 < period < 1.6
    assert len(strikes) >= 0.7 * (walk.duration - 4) / period  # less the rests at both ends
    assert len(heel_strikes(recording("knock"))) < 3  # no gait in knocking


def test_windows_count_and_too_short():
    m = recording("knock")
    pieces = windows(resample(m, 30), 125, 25)
    assert len(pieces) == (resample(m, 30).num_frames - 125) // 25 + 1
    assert pieces[1].metadata["window_start"] == 25
    with pytest.raises(DataError, match="too short for a 125-frame window"):
        windows(m.with_positions(m.positions[:100]), 125, 25)


def test_normaliser_round_trip_and_checks(tmp_path, rng):
    data = rng.normal(3.0, 2.0, size=(20, 125, 15, 3)).astype(np.float32)
    data[..., 0, 0] = 1.0  # a constant channel is scaled as if its spread were 1 mm
    norm = Normaliser.fit(data)
    z = norm.transform(data)
    assert abs(z.reshape(-1, 45).mean(0)).max() < 1e-4 and abs(z.reshape(-1, 45)[:, 1:].std(0) - 1).max() < 1e-3
    assert norm.std[0] == np.float32(1e-3) and np.allclose(norm.transform(data + 0.002)[..., 0, 0], 2.0, atol=1e-3)
    np.testing.assert_allclose(norm.inverse(z), data, atol=1e-4)
    np.testing.assert_allclose(norm.transform(data.reshape(20, 125, 45)), z.reshape(20, 125, 45), atol=1e-6)
    norm.save(tmp_path / "n.json")
    np.testing.assert_array_equal(Normaliser.load(tmp_path / "n.json").std, norm.std)
    with pytest.raises(DataError, match="fitted on 45 channels"):
        norm.transform(np.zeros((3, 14, 3)))


def test_splits():
    subjects = np.repeat(["a", "b", "c", "d", "e"], 20)
    labels = np.tile(["x", "y"], 50)
    loso = leave_one_subject_out(subjects)
    assert len(loso) == 5 and all(
        len(set(subjects[test])) == 1 and subjects[test][0] not in subjects[train] for train, test in loso
    )
    recordings = np.array([f"{s}/{label}/{i // 4}" for i, (s, label) in enumerate(zip(subjects, labels, strict=True))])
    folds = stratified_group_kfold(labels, recordings, k=10)  # 50 recordings of 2 windows
    assert len(folds) == 10 and all(4 <= (labels[test] == "x").sum() <= 6 for _, test in folds)  # 2-3 recordings
    assert all(not set(recordings[train]) & set(recordings[test]) for train, test in folds)
    groups = subject_groups(subjects, k=2, seed=1)
    assert all(not set(subjects[a]) & set(subjects[b]) for a, b in groups)
    assert sorted(np.concatenate([t for _, t in groups]).tolist()) == list(range(100))
    assert len(holdout_subjects(subjects.tolist(), 0.4, seed=3)) == 2
    with pytest.raises(DataError, match="at least 20 recordings of each class; 'x' has 8"):
        stratified_group_kfold(labels[:30], recordings[:30], k=20)


def test_mirror_swaps_sides_and_is_an_involution():
    walk = recording()
    once = mirror(walk)
    np.testing.assert_allclose(mirror(once).positions, walk.positions, atol=1e-4)
    for name, length in bone_lengths(walk).items():
        assert abs(bone_lengths(once)[name] - length) < 1e-5
    # the mirrored left ankle follows the original right ankle's height
    np.testing.assert_allclose(
        once.positions[:, BML15.index("left_ankle"), 2], walk.positions[:, BML15.index("right_ankle"), 2], atol=1e-5
    )
    assert once.metadata["mirrored"] is True


def test_control_spec_and_pair_dataset():
    spec = ControlSpec(("action", "affect"), {"action": ("knock", "walk"), "affect": ("angry", "sad")})
    np.testing.assert_array_equal(spec.encode({"action": "walk", "affect": "angry"}), [0, 1, 1, 0])
    with pytest.raises(LabelError, match="valid affects: angry, sad"):
        spec.encode({"action": "walk", "affect": "happy"})
    with pytest.raises(LabelError, match="known fields"):
        ControlSpec(("style",), {"action": ("walk",)})
    windows_ = np.random.default_rng(0).normal(size=(3, 125, 15, 3))
    data = PairDataset(windows_, np.eye(3, 4), ["a", "b", "c"], pair_stride=25)
    assert len(data) == 3 * 4
    item = data[5]
    assert item["prior"].shape == (25, 45) and item["future"].shape == (25, 45)
    np.testing.assert_allclose(item["future"].numpy(), windows_[1, 50:75].reshape(25, 45), atol=1e-6)
    assert item["subject"] == "b" and item["offset"] == 25
    with pytest.raises(DataError, match="do not fit"):
        PairDataset(windows_, np.eye(3, 4), ["a", "b", "c"], prior=100, future=50)
