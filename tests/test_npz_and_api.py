import numpy as np
import pytest

import motionsynth
from motionsynth import BML15, Motion, MotionFormatError, MotionsynthError


def motion(frames=4, seed=0, **labels):
    positions = np.random.default_rng(seed).normal(size=(frames, 15, 3))
    gaps = np.zeros((frames, 15), bool)
    gaps[1, 3] = True
    return Motion(
        positions, 30.0, BML15, labels=labels, subject="ale", source="test", gaps=gaps, metadata={"repetition": 2}
    )


def test_npz_round_trip_of_many_motions(tmp_path):
    motions = [motion(4, 0, action="walk"), motion(7, 1, action="knock", affect="sad")]
    path = tmp_path / "many.npz"
    motionsynth.save(motions, path)
    back = motionsynth.load_many(path)
    assert len(back) == 2
    for a, b in zip(motions, back):
        np.testing.assert_array_equal(a.positions, b.positions)
        np.testing.assert_array_equal(a.gaps, b.gaps)
        assert (a.labels, a.subject, a.fps, a.metadata, a.skeleton) == (
            b.labels,
            b.subject,
            b.fps,
            b.metadata,
            b.skeleton,
        )
    with pytest.raises(MotionsynthError, match="holds 2 motions; use load_many"):
        motionsynth.load(path)


def test_single_motion_npz_loads_with_load(tmp_path):
    path = tmp_path / "one.npz"
    motionsynth.save(motion(action="walk"), path)
    assert motionsynth.load(path).labels == {"action": "walk"}


@pytest.mark.parametrize("content, message", [(b"not a zip", "cannot read NPZ"), (b"", "cannot read NPZ")])
def test_bad_npz(tmp_path, content, message):
    path = tmp_path / "bad.npz"
    path.write_bytes(content)
    with pytest.raises(MotionFormatError, match=message):
        motionsynth.load_many(path)


def test_npz_from_another_program_is_refused(tmp_path):
    path = tmp_path / "other.npz"
    np.savez(path, positions=np.zeros((2, 15, 3)))
    with pytest.raises(MotionFormatError, match="missing keys"):
        motionsynth.load(path)


def test_pickled_npz_is_refused_without_running_code(tmp_path):
    path = tmp_path / "pickle.npz"
    np.savez(path, format_version=np.int64(1), positions=np.array([object()], dtype=object))
    with pytest.raises(MotionFormatError):
        motionsynth.load(path)


def test_unknown_suffix_and_unwritable_folder(tmp_path):
    with pytest.raises(MotionFormatError, match="unknown file type '.txt'"):
        motionsynth.save(motion(), tmp_path / "x.txt")
    with pytest.raises(MotionsynthError, match="does not exist"):
        motionsynth.save(motion(), tmp_path / "missing" / "x.npz")
    with pytest.raises(MotionsynthError, match="writing BVH"):
        motionsynth.save(motion(), tmp_path / "x.bvh")


def test_motion_rejects_bad_shapes_and_values():
    with pytest.raises(motionsynth.DataError, match=r"shape \(T, 15, 3\)"):
        Motion(np.zeros((4, 14, 3)), 30, BML15)
    with pytest.raises(motionsynth.DataError, match="NaN or Inf"):
        Motion(np.full((4, 15, 3), np.nan), 30, BML15)
    with pytest.raises(motionsynth.DataError, match="fps"):
        Motion(np.zeros((4, 15, 3)), 0, BML15)


def test_skeleton_mirror_and_bones():
    assert BML15.num_joints == 15 and len(BML15.bones) == 14
    assert BML15.joint_names[BML15.mirror[BML15.index("left_knee")]] == "right_knee"
    with pytest.raises(motionsynth.LabelError, match="valid joints"):
        BML15.index("tail")
    with pytest.raises(motionsynth.LabelError, match="known skeletons: bml15"):
        motionsynth.get_skeleton("smpl")


def test_a_notebook_needs_only_import_motionsynth(tmp_path):
    """Prepare, train, generate a timeline and save through the top-level names alone."""
    import motionsynth as ms

    motions = ms.load_many("synthetic:subjects=2,repetitions=1,walks=1")
    data = ms.save_prepared(ms.prepare(motions, ms.PrepareOptions(test_fraction=0.5), progress=False), tmp_path / "p")
    run = ms.train(ms.Config.from_toml("smoke"), data, tmp_path / "runs", progress=False)
    takes = ms.Synthesizer.from_run(run).sample(timeline="walk:2,knock:2", count=2)
    ms.save(takes, tmp_path / "takes.npz")
    assert len(ms.load_many(tmp_path / "takes.npz")) == 2 and ms.load_prepared(data).windows.shape[1] == 125
    assert set(ms.__all__) >= {"Synthesizer", "train", "reproduce", "compare", "evaluate_run", "load", "save"}
    with pytest.raises(AttributeError, match="no attribute 'nothing'"):
        ms.nothing  # noqa: B018
    import subprocess
    import sys

    light = "import sys, motionsynth; assert 'torch' not in sys.modules; motionsynth.Synthesizer; assert 'torch' in sys.modules"
    assert subprocess.run([sys.executable, "-c", light], capture_output=True).returncode == 0  # loaded on first use
