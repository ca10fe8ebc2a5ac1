"""ASF/AMC: forward kinematics known answers, the real CMU subject 11 trial, errors."""

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

import motionsynth
from motionsynth import BML15, MotionFormatError
from motionsynth.core.skeleton import bone_lengths
from motionsynth.export.bvh import write_bvh
from motionsynth.formats.asfamc import read_amc
from motionsynth.formats.bvh import read_bvh
from tests.conftest import REAL

CMU_AMC = REAL / "cmu" / "11_01.amc"

TINY_ASF = """# a root and an arm whose local frame is turned 90 degrees about Z
:version 1.10
:units
  length 1.0
  angle deg
:root
   order TX TY TZ RX RY RZ
   axis XYZ
   position 0 0 0
   orientation 0 0 0
:bonedata
  begin
     id 1
     name arm
     direction 1 0 0
     length 2
     axis 0 0 90 XYZ
    dof rx
    limits (-180.0 180.0)
  end
  begin
     id 2
     name hand
     direction 1 0 0
     length 1
     axis 0 0 0 XYZ
  end
:hierarchy
  begin
    root arm
    arm hand
  end
"""
TINY_AMC = """:FULLY-SPECIFIED
:DEGREES
1
root 0 0 0 0 0 0
arm 0
2
root 1 2 3 0 0 0
arm 90
"""


def write_pair(tmp_path, asf=TINY_ASF, amc=TINY_AMC):
    (tmp_path / "7.asf").write_text(asf)
    (tmp_path / "7_01.amc").write_text(amc)
    return tmp_path / "7_01.amc"


def test_forward_kinematics_known_answer(tmp_path):
    motion = read_amc(write_pair(tmp_path), unit_scale=1.0, fps=30.0)
    assert motion.skeleton.joint_names == ("root", "arm", "hand") and motion.skeleton.parents == (-1, 0, 1)
    assert motion.fps == 30.0 and motion.subject == "7" and motion.metadata["trial"] == "01"
    z_up = np.array([[1.0, 0, 0], [0, 0, -1], [0, 1, 0]])  # file Y up -> Z up
    # frame 1 at rest: the hand joint (the arm's end) 2 units along +X
    np.testing.assert_allclose(motion.positions[0, 2], [2, 0, 0], atol=1e-6)
    # frame 2: rx = 90 in the arm's frame C = Rz(90) is a rotation of 90 degrees about C x = +Y,
    # which turns the arm's direction +X to -Z; the root moved to (1, 2, 3)
    expected = np.array([1.0, 2, 3]) + 2 * np.array([0.0, 0, -1])
    np.testing.assert_allclose(motion.positions[1, 2], z_up @ expected, atol=1e-6)
    np.testing.assert_allclose(motion.positions[1, 0], z_up @ np.array([1.0, 2, 3]), atol=1e-6)
    # the default unit: inches over the ASF's length factor
    assert read_amc(tmp_path / "7_01.amc").metadata["unit_scale"] == pytest.approx(0.0254)


def test_radians_and_the_order_of_dof(tmp_path):
    asf = TINY_ASF.replace("axis 0 0 90 XYZ\n    dof rx", "axis 0 0 0 XYZ\n    dof rz rx")
    amc = (
        TINY_AMC.replace(":DEGREES", ":RADIANS")
        .replace("arm 0", "arm 0 0")
        .replace("arm 90", f"arm {np.pi / 2} {np.pi / 2}")
    )
    motion = read_amc(write_pair(tmp_path, asf, amc), unit_scale=1.0)
    # about Z first (+X -> +Y), then about the fixed X (+Y -> +Z)
    z_up = np.array([[1.0, 0, 0], [0, 0, -1], [0, 1, 0]])
    np.testing.assert_allclose(motion.positions[1, 1], z_up @ [1, 2, 3], atol=1e-6)  # the arm starts at the root
    np.testing.assert_allclose(motion.positions[1, 2], z_up @ (np.array([1.0, 2, 3]) + [0, 0, 2]), atol=1e-6)


def test_bad_files_are_one_clear_error(tmp_path):
    amc = write_pair(tmp_path, amc=TINY_AMC.replace("arm 90\n", ""))
    with pytest.raises(MotionFormatError, match="frame 2: bone arm needs 1 values, got nothing"):
        read_amc(amc)
    (tmp_path / "7.asf").unlink()
    (tmp_path / "a.asf").write_text(TINY_ASF)
    (tmp_path / "b.asf").write_text(TINY_ASF)
    with pytest.raises(MotionFormatError, match="no 7.asf beside it .ASF files there: a.asf, b.asf.; pass asf="):
        read_amc(amc)
    with pytest.raises(MotionFormatError, match="no :hierarchy section"):
        read_amc(amc, asf=write_asf(tmp_path, TINY_ASF.split(":hierarchy")[0]))
    nameless = TINY_ASF.replace("name hand", "name")  # a name line without its value (found by the test below)
    with pytest.raises(MotionFormatError, match="ASF bone '\\?' is malformed .it has no name"):
        read_amc(amc, asf=write_asf(tmp_path, nameless))


def write_asf(tmp_path, text):
    (tmp_path / "broken.asf").write_text(text)
    return tmp_path / "broken.asf"


@pytest.fixture
def cmu_amc():
    if not CMU_AMC.is_file():
        pytest.skip(f"real CMU ASF/AMC pair not found at {CMU_AMC} (../shared/data/real is absent)")
    return CMU_AMC


def test_cmu_subject_11_maps_to_bml15_and_exports_to_bvh(cmu_amc, tmp_path):
    motion = motionsynth.load(cmu_amc, skeleton="bml15")
    assert motion.skeleton == BML15 and motion.positions.shape == (597, 15, 3) and motion.fps == 120.0
    assert motion.metadata["joint_map"]["left_hip"] == "lfemur" and motion.metadata["joint_map"]["neck"] == "lowerneck"
    lengths = bone_lengths(motion.positions.astype(np.float64), BML15.bones)
    named = {
        f"{BML15.joint_names[a]}-{BML15.joint_names[b]}": v
        for (a, b), v in zip(BML15.bones, lengths.mean(0), strict=True)
    }
    assert 0.35 < named["left_hip-left_knee"] < 0.5 and 0.35 < named["left_knee-left_ankle"] < 0.5  # metres
    assert 0.25 < named["left_shoulder-left_elbow"] < 0.4 and 0.1 < named["pelvis-left_hip"] < 0.2
    assert lengths.std(axis=0).max() < 0.002  # rigid bones
    z = motion.positions[..., 2]
    assert (z[:, BML15.index("head")] > z[:, BML15.index("pelvis")] + 0.3).all()  # upright throughout
    assert 0 < z[:, [BML15.index("left_ankle"), BML15.index("right_ankle")]].min() < 0.15  # feet on the floor
    write_bvh(motion, tmp_path / "11_01.bvh")
    back = read_bvh(tmp_path / "11_01.bvh", unit_scale=0.01)
    order = [back.skeleton.joint_names.index(n) for n in BML15.joint_names]
    assert np.linalg.norm(back.positions[:, order] - motion.positions, axis=-1).max() < 0.001


def test_a_folder_of_amc_files_loads(cmu_amc, tmp_path):
    for name in ("11.asf", "11_01.amc"):
        (tmp_path / name).write_bytes((cmu_amc.parent / name).read_bytes())
    (motion,) = motionsynth.load_many(tmp_path, skeleton="bml15")
    assert motion.subject == "11" and motion.num_frames == 597


@settings(max_examples=150, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(st.data())
def test_mutated_files_raise_only_format_errors(tmp_path, data):
    """Lines of the tiny pair dropped, duplicated or with a token replaced: a Motion or a
    MotionFormatError, never another exception."""
    which = data.draw(st.sampled_from(["asf", "amc"]))
    lines = (TINY_ASF if which == "asf" else TINY_AMC).splitlines()
    for _ in range(data.draw(st.integers(1, 3))):
        i = data.draw(st.integers(0, len(lines) - 1))
        action = data.draw(st.sampled_from(["drop", "twice", "token"]))
        if action == "drop":
            del lines[i]
        elif action == "twice":
            lines.insert(i, lines[i])
        elif lines[i].split():
            tokens = lines[i].split()
            tokens[data.draw(st.integers(0, len(tokens) - 1))] = data.draw(
                st.sampled_from(["0", "-1", "nan", "1e400", "XYQ", "tx", "root", "arm", "hand", ":x", "", "("])
            )
            lines[i] = " ".join(tokens)
        if not lines:
            lines = [""]
    text = "\n".join(lines) + "\n"
    amc = write_pair(tmp_path, *((text, TINY_AMC) if which == "asf" else (TINY_ASF, text)))
    try:
        motion = read_amc(amc)
    except MotionFormatError:
        return
    assert motion.positions.ndim == 3


def test_an_asf_elsewhere_and_a_frame_rate_from_the_command_line(tmp_path, capsys):
    from motionsynth.cli.main import main

    write_pair(tmp_path)
    motions = tmp_path / "motions"
    motions.mkdir()
    (tmp_path / "7_01.amc").rename(motions / "7_01.amc")
    assert main(["data", "info", str(motions), "--json"]) == 2
    assert "cannot tell which skeleton it uses" in capsys.readouterr().err
    assert main(["data", "info", str(motions), "--asf", str(tmp_path / "7.asf"), "--source-fps", "30", "--json"]) == 0
    assert __import__("json").loads(capsys.readouterr().out)["fps"] == [30.0]
