import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

import motionsynth
from motionsynth import BML15, LabelError, MotionFormatError
from motionsynth.formats.bvh import forward_kinematics, parse_bvh, read_bvh
from motionsynth.formats.jointmap import map_to_bml15

TINY = """HIERARCHY
ROOT Hips
{
  OFFSET 0 0 0
  CHANNELS 6 Xposition Yposition Zposition Zrotation Xrotation Yrotation
  JOINT Arm
  {
    OFFSET 1 0 0
    CHANNELS 4 Yposition Zrotation Yrotation Xrotation
    End Site
    {
      OFFSET 1 0 0
    }
  }
}
MOTION
Frames: 2
Frame Time: 0.5
0 0 0 0 0 0 0 0 0 0
1 2 3 90 0 0 5 0 0 0
"""


def write(tmp_path, text, name="tiny.bvh"):
    path = tmp_path / name
    path.write_text(text)
    return path


def test_forward_kinematics_known_answer_with_position_channel_on_a_child():
    data = parse_bvh(TINY)
    joints, sites = forward_kinematics(data)
    assert data.fps == 2.0
    np.testing.assert_allclose(joints[0], [[0, 0, 0], [1, 0, 0]], atol=1e-12)
    np.testing.assert_allclose(sites[0], [[2, 0, 0]], atol=1e-12)
    # frame 1: root at (1, 2, 3) turned 90 degrees about Z; the child's Y offset is replaced by 5
    np.testing.assert_allclose(joints[1, 0], [1, 2, 3], atol=1e-12)
    np.testing.assert_allclose(joints[1, 1], [1 - 5, 2 + 1, 3], atol=1e-12)
    np.testing.assert_allclose(sites[1, 0], [1 - 5, 2 + 2, 3], atol=1e-12)


def test_y_up_becomes_z_up_and_scale_is_applied(tmp_path):
    motion = read_bvh(write(tmp_path, TINY), unit_scale=0.5)
    np.testing.assert_allclose(motion.positions[1, 0], [0.5, -1.5, 1.0], atol=1e-6)
    assert motion.metadata["unit_scale"] == 0.5 and motion.metadata["unit_scale_source"] == "given"
    assert motion.skeleton.joint_names == ("Hips", "Arm")


def test_channel_order_is_the_rotation_order():
    """The arm's rotation channels, listed Z Y X or X Y Z, are applied in the order listed
    (intrinsic rotations, as the BVH format defines): scipy's Euler angles are the reference."""
    from scipy.spatial.transform import Rotation

    swapped = TINY.replace("Zrotation Yrotation Xrotation\n", "Xrotation Yrotation Zrotation\n")
    root = Rotation.from_euler("Z", 90, degrees=True)
    arm = np.array([1.0, 2, 3]) + root.apply([1.0, 0, 0])  # the arm's Y position channel is 0 now
    for text, order in ((TINY, "ZYX"), (swapped, "XYZ")):
        joints, sites = forward_kinematics(parse_bvh(text.replace("5 0 0 0", "0 30 40 50")))
        expected = arm + (root * Rotation.from_euler(order, [30, 40, 50], degrees=True)).apply([1.0, 0, 0])
        np.testing.assert_allclose(joints[1, 1], arm, atol=1e-9)
        np.testing.assert_allclose(sites[1, 0], expected, atol=1e-9)


def test_matches_an_independent_bvh_library(real_bvh):
    pybvh = pytest.importorskip("pybvh", reason="pybvh (dev extra) gives the independent reference")
    for path in real_bvh[:3]:
        ours = forward_kinematics(parse_bvh(path.read_text()))[0]
        theirs = pybvh.read_bvh_file(str(path)).joint_positions(centered="world")
        np.testing.assert_allclose(ours, theirs, atol=1e-6)


def test_real_bvh_maps_onto_bml15(real_bvh):
    for path in real_bvh:
        motion = motionsynth.load(path, skeleton="bml15")
        assert motion.skeleton is BML15 and motion.fps == pytest.approx(120, rel=1e-3)
        p = motion.positions
        for side in ("left", "right"):
            thigh = np.linalg.norm(p[:, BML15.index(f"{side}_hip")] - p[:, BML15.index(f"{side}_knee")], axis=-1)
            shank = np.linalg.norm(p[:, BML15.index(f"{side}_knee")] - p[:, BML15.index(f"{side}_ankle")], axis=-1)
            assert 0.3 < thigh.min() and thigh.max() < 0.55, (path.name, thigh.mean())
            assert 0.3 < shank.min() and shank.max() < 0.55, (path.name, shank.mean())
        assert (p[:, BML15.index("head"), 2] > p[:, BML15.index("pelvis"), 2]).all()
        assert motion.metadata["unit_scale_source"].startswith("inferred")
        assert motion.metadata["joint_map"]["left_shoulder"] == "LeftArm"
        assert motion.labels["action"] in {"walk", "run", "jump", "punch"} and motion.labels["affect"]


def test_mixamo_and_smpl_style_names_map():
    from motionsynth import Motion, Skeleton

    names = ["mixamorig:Hips", "mixamorig:Spine", "mixamorig:Neck", "mixamorig:Head"]
    for side in ("Left", "Right"):
        names += [f"mixamorig:{side}{n}" for n in ("Shoulder", "Arm", "ForeArm", "Hand", "UpLeg", "Leg", "Foot")]
    parents = [-1, 0, 1, 2] + [2, 4, 5, 6, 0, 8, 9] + [2, 11, 12, 13, 0, 15, 16]
    skeleton = Skeleton("mixamo", tuple(names), tuple(parents), tuple(range(len(names))))
    positions = np.random.default_rng(0).normal(size=(3, len(names), 3))
    mapped = map_to_bml15(Motion(positions, 30, skeleton))
    assert mapped.metadata["joint_map"]["left_shoulder"] == "mixamorig:LeftArm"
    np.testing.assert_allclose(
        mapped.positions[:, BML15.index("right_knee")], positions[:, names.index("mixamorig:RightLeg")], rtol=1e-6
    )
    smpl = Skeleton("smpl", ("pelvis", "L_Hip", "R_Hip"), (-1, 0, 0), (0, 2, 1))
    with pytest.raises(LabelError, match="no joint for head"):
        map_to_bml15(Motion(np.zeros((1, 3, 3)), 30, smpl))


@pytest.mark.parametrize(
    "mutate, message",
    [
        (
            lambda t: t.replace("Zrotation Xrotation Yrotation", "Zrotation Xrotation Wrotation"),
            "line 5: unknown channel 'Wrotation'",
        ),
        (lambda t: t.replace("    }\n  }\n}", "    }\n  }\n"), "file ends where|MOTION"),
        (lambda t: t.replace("  }\n}\nMOTION", "  }\n}\n}\nMOTION"), "unbalanced braces"),
        (lambda t: "HIERARCHY\nMOTION\nFrames: 1\nFrame Time: 0.1\n\n", "empty hierarchy"),
        (
            lambda t: t.replace("OFFSET 1 0 0\n    CHANNELS", "OFFSET 1 zero 0\n    CHANNELS"),
            "line 8: OFFSET value must be a number",
        ),
        (lambda t: t.replace("1 2 3 90", "1 2 nan 90"), "frame 2 holds NaN or Inf"),
        (lambda t: t.replace("1 2 3 90 0 0 5 0 0 0", "1 2 3 90 0 0 5 0 0"), "line 20: frame 2 has 9 values"),
        (lambda t: t.replace("Frames: 2", "Frames: 3"), "'Frames: 3' but only 2"),
        (lambda t: t.replace("Frame Time: 0.5", "Frame Time: 0"), "Frame Time > 0"),
        (lambda t: t.replace("MOTION", "MOTIONS"), "no 'MOTION' section"),
    ],
)
def test_bad_bvh_raises_typed_error_with_line(tmp_path, mutate, message):
    path = write(tmp_path, mutate(TINY))
    with pytest.raises(MotionFormatError, match=message) as caught:
        read_bvh(path)
    assert str(path) in str(caught.value)


def test_binary_garbage_is_a_format_error(tmp_path):
    path = tmp_path / "x.bvh"
    path.write_bytes(b"\xff\xfe\x00HIERARCHY")
    with pytest.raises(MotionFormatError, match="not a text file"):
        read_bvh(path)


@settings(max_examples=300, deadline=None)
@given(st.text(max_size=300))
def test_fuzz_random_text_raises_only_format_errors(text):
    try:
        data = parse_bvh(text, "fuzz.bvh")
    except MotionFormatError:
        return
    forward_kinematics(data)


@settings(max_examples=400, deadline=None)
@given(
    st.lists(
        st.tuples(
            st.integers(0, len(TINY) - 1),
            st.sampled_from(["", "{", "}", " ", "\n", "x", "-", "9", "JOINT", "End Site", "CHANNELS 3", "nan"]),
        ),
        min_size=1,
        max_size=5,
    )
)
def test_fuzz_mutated_files_raise_only_format_errors(edits):
    text = TINY
    for position, replacement in edits:
        text = text[:position] + replacement + text[position + 1 :]
    try:
        data = parse_bvh(text, "fuzz.bvh")
    except MotionFormatError:
        return
    joints, _ = forward_kinematics(data)
    assert np.isfinite(joints).all()
