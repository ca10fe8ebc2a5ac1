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


@pytest.mark.parametrize("action", ["walk", "throw"])
def test_bvh_round_trip_within_a_millimetre(tmp_path, action):
    motion = rigid_motion(action)
    write_bvh(motion, tmp_path / "m.bvh")
    back = read_bvh(tmp_path / "m.bvh", unit_scale=0.01)
    assert set(BML15.joint_names) <= set(back.skeleton.joint_names)
    order = [back.skeleton.joint_names.index(n) for n in BML15.joint_names]
    error = np.linalg.norm(back.positions[:, order] - motion.positions, axis=-1)
    assert error.max() < 0.001, error.max()
    assert back.fps == pytest.approx(60.0)


def test_bvh_read_by_an_independent_library(tmp_path):
    pybvh = pytest.importorskip("pybvh", reason="pybvh (dev extra) is the independent reader")
    motion = rigid_motion()
    write_bvh(motion, tmp_path / "m.bvh")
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
    assert main(["export", str(tmp_path / "missing.npz"), "--format", "bvh", "--out", str(tmp_path / "x")]) == 2
    assert "does not exist" in capsys.readouterr().err


def test_bvh_export_refuses_degenerate_bones():
    p = rigid_motion().positions.copy()
    p[3, BML15.index("left_elbow")] = p[3, BML15.index("left_shoulder")]
    with pytest.raises(motionsynth.MotionsynthError, match="zero length"):
        format_bvh(Motion(p, 60.0, BML15))
