import csv
import io

import numpy as np
import pytest

import motionsynth
from motionsynth import BML15, Motion
from motionsynth.cli.main import main
from motionsynth.data.synthetic.actions import AFFECTS, arm_action, walk
from motionsynth.data.synthetic.body import body_positions, make_subjects, place_in_world
from motionsynth.export.bvh import format_bvh, write_bvh
from motionsynth.export.csv import format_csv
from motionsynth.formats.bvh import Y_UP_TO_Z_UP, read_bvh


def rigid_motion(action="walk"):
    """Noise-free synthetic motion: bones exactly rigid."""
    subject = make_subjects(2, 0)[1]
    rng = np.random.default_rng(3)
    pose, heading = (
        walk(subject, AFFECTS["happy"], rng, 4.0, 60.0)
        if action == "walk"
        else arm_action(action, subject, AFFECTS["angry"], rng, 60.0)
    )
    return Motion(
        place_in_world(subject, body_positions(subject, pose), heading, np.array([1.0, -2.0])),
        60.0,
        BML15,
        labels={"action": action},
    )


def stretchy_motion(action="walk"):
    """Bones that change length from frame to frame by about 4 %, as generated motion does."""
    motion = rigid_motion(action)
    noise = np.random.default_rng(5).normal(0, 0.012, motion.positions.shape)
    return motion.with_positions(motion.positions + noise)


def round_trip_error(path, motion):
    back = read_bvh(path, unit_scale=0.01)
    assert set(BML15.joint_names) <= set(back.skeleton.joint_names)
    assert back.fps == pytest.approx(motion.fps)
    order = [back.skeleton.joint_names.index(n) for n in BML15.joint_names]
    return np.linalg.norm(back.positions[:, order] - motion.positions, axis=-1).max()


@pytest.mark.parametrize("action", ["walk", "throw"])
def test_bvh_round_trip_within_a_millimetre(tmp_path, action):
    for motion in (rigid_motion(action), stretchy_motion(action)):
        write_bvh(motion, tmp_path / "m.bvh")
        assert round_trip_error(tmp_path / "m.bvh", motion) < 0.001


def test_rigid_bvh_is_exact_only_for_rigid_bones(tmp_path):
    write_bvh(rigid_motion(), tmp_path / "rigid.bvh", rigid=True)
    assert round_trip_error(tmp_path / "rigid.bvh", rigid_motion()) < 0.001
    assert "Xposition" not in (tmp_path / "rigid.bvh").read_text().split("JOINT", 1)[1].split("MOTION")[0]
    write_bvh(stretchy_motion(), tmp_path / "stretchy.bvh", rigid=True)
    assert round_trip_error(tmp_path / "stretchy.bvh", stretchy_motion()) > 0.005


def test_bvh_read_by_an_independent_library(tmp_path):
    """bvhio (dev extra) reads position channels on any joint: the default, exact file."""
    bvhio = pytest.importorskip("bvhio", reason="bvhio (dev extra) is the independent reader")
    motion = stretchy_motion()
    write_bvh(motion, tmp_path / "m.bvh")
    root = bvhio.readAsHierarchy(str(tmp_path / "m.bvh"))
    for frame in (0, 57, motion.num_frames - 1):
        root.loadPose(frame)
        for joint, _, _ in root.layout():
            if joint.Name in BML15.joint_names:
                position = np.array(joint.PositionWorld) @ Y_UP_TO_Z_UP.T * 0.01
                assert np.abs(position - motion.positions[frame, BML15.index(joint.Name)]).max() < 0.001


def test_rigid_bvh_read_by_a_second_independent_library(tmp_path):
    """pybvh (dev extra) models rotations only: the ``rigid`` file of a rigid motion."""
    pybvh = pytest.importorskip("pybvh", reason="pybvh (dev extra) is the independent reader")
    motion = rigid_motion()
    write_bvh(motion, tmp_path / "m.bvh", rigid=True)
    theirs = pybvh.read_bvh_file(str(tmp_path / "m.bvh"))
    names = list(theirs.joint_names)
    positions = theirs.joint_positions(centered="world") @ Y_UP_TO_Z_UP.T * 0.01
    for j, name in enumerate(BML15.joint_names):
        assert np.abs(positions[:, names.index(name)] - motion.positions[:, j]).max() < 0.001, name


def test_csv_has_a_header_and_one_column_per_coordinate():
    motion = rigid_motion("knock")
    rows = list(csv.reader(io.StringIO(format_csv(motion))))
    assert rows[0][:5] == ["frame", "time_s", "head_x", "head_y", "head_z"] and len(rows[0]) == 2 + 45
    assert len(rows) == motion.num_frames + 1
    np.testing.assert_allclose(np.array(rows[5][2:], float), motion.positions[4].ravel(), atol=1e-6)


def test_export_cli_every_format(tmp_path, capsys):
    motions = [rigid_motion("walk"), rigid_motion("lift")]
    motionsynth.save(motions, tmp_path / "gen.npz")
    for fmt in ("bvh", "csv", "npz"):
        assert main(["export", str(tmp_path / "gen.npz"), "--format", fmt, "--out", str(tmp_path / fmt)]) == 0
        files = sorted((tmp_path / fmt).iterdir())
        assert [f.name for f in files] == [f"gen-000-walk.{fmt}", f"gen-001-lift.{fmt}"]
    assert (
        main(["export", str(tmp_path / "gen.npz"), "--format", "bvh", "--rigid-bones", "--out", str(tmp_path / "r")])
        == 0
    )
    assert "differs from its mean length by up to 0.0 mm" in capsys.readouterr().out
    assert main(["export", str(tmp_path / "missing.npz"), "--format", "bvh", "--out", str(tmp_path / "x")]) == 2
    assert "does not exist" in capsys.readouterr().err


def test_bvh_export_refuses_degenerate_bones():
    p = rigid_motion().positions.copy()
    p[3, BML15.index("left_elbow")] = p[3, BML15.index("left_shoulder")]
    with pytest.raises(motionsynth.MotionsynthError, match="zero length"):
        format_bvh(Motion(p, 60.0, BML15))
