import warnings

import numpy as np
import pytest
from hypothesis import HealthCheck, example, given, settings
from hypothesis import strategies as st

import motionsynth
from motionsynth import BML15, Motion, MotionFormatError
from motionsynth.formats.ptd import (
    INCH,
    MotionFormatWarning,
    format_ptd,
    parse_bml_name,
    parse_ptd,
    ptd_motion,
    read_ptd,
)

# Bone lengths measured on the real file (shared/data/README.md), metres.
REAL_BONES = {
    ("neck", "head"): 0.171, ("neck", "left_shoulder"): 0.157, ("left_shoulder", "left_elbow"): 0.297,
    ("left_elbow", "left_wrist"): 0.281, ("neck", "pelvis"): 0.516, ("pelvis", "left_hip"): 0.120,
    ("left_hip", "left_knee"): 0.454, ("left_knee", "left_ankle"): 0.391,
}  # fmt: skip


def frame_line(values):
    return " ".join(f"{v:g}" for v in values) + " "


def ptd_bytes(frames: np.ndarray, header: int | None = None) -> bytes:
    header = len(frames) if header is None else header
    return (f"{header}\n" + "\n".join(frame_line(f) for f in frames) + "\n").encode()


def test_real_file_shape_units_and_bones(real_ptd):
    with pytest.warns(MotionFormatWarning, match="1500 frames but 1501"):
        motion = motionsynth.load(real_ptd)
    assert motion.positions.shape == (1500, 15, 3)
    assert motion.positions.dtype == np.float32
    assert motion.fps == 60
    assert motion.labels == {"action": "walk", "affect": "neutral"} and motion.subject == "ale"
    for (a, b), expected in REAL_BONES.items():
        length = np.linalg.norm(motion.positions[:, BML15.index(a)] - motion.positions[:, BML15.index(b)], axis=-1)
        assert abs(length.mean() - expected) < 0.005, (a, b, length.mean())
    # Z is up: the head is above the ankles in every frame
    assert (motion.positions[:, BML15.index("head"), 2] > motion.positions[:, BML15.index("left_ankle"), 2] + 1.0).all()


def test_real_file_round_trip_is_exact_to_printed_precision(real_ptd, tmp_path):
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", MotionFormatWarning)
        motion = read_ptd(real_ptd)
        original = parse_ptd(real_ptd.read_bytes())
    out = tmp_path / "copy.ptd"
    motionsynth.save(motion, out)
    assert np.array_equal(parse_ptd(out.read_bytes()), original)


def test_gaps_are_filled_by_interpolation_counted_and_written_back(tmp_path):
    frames = np.tile(np.arange(45, dtype=float) + 1.0, (5, 1))
    frames[:, 0] = [10, 20, 30, 40, 50]
    frames[2, 0:3] = 0.0  # joint 0 missing in frame 2
    frames[0, 3:6] = 0.0  # joint 1 missing in frame 0: takes the nearest valid value
    path = tmp_path / "ale_walk_nu_1_fin.ptd"
    path.write_bytes(ptd_bytes(frames))
    motion = read_ptd(path)
    assert motion.gap_count == 2
    assert motion.positions[2, 0, 0] == pytest.approx(30 * INCH)
    assert motion.positions[0, 1, 0] == pytest.approx(4 * INCH)
    assert np.array_equal(parse_ptd(format_ptd(motion)), frames)


def test_header_larger_than_lines_is_an_error(tmp_path):
    path = tmp_path / "x.ptd"
    path.write_bytes(ptd_bytes(np.ones((3, 45)), header=4))
    with pytest.raises(MotionFormatError, match="promises 4 frames but the file holds 3"):
        read_ptd(path)


@pytest.mark.parametrize(
    "content, message",
    [
        (b"", "header must be the frame count"),
        (b"abc\n", "line 1: header must be the frame count"),
        (b"0\n", "at least 1"),
        (b"2\n" + b"1 " * 45 + b"\n" + b"1 " * 44 + b"\n", "line 3: expected 45 numbers"),
        (b"1\n" + b"1 " * 44 + b"x1\n", "line 2: 'x1' is not a number"),
        (b"1\n" + b"1 " * 44 + b"nan\n", "line 2: NaN or Inf"),
        (b"1\n" + b"1 " * 44 + b"inf\n", "line 2: NaN or Inf"),
        (b"2\n" + b"1 " * 45 + b"\n", "promises 2 frames"),
        (b"1\n" + b"0 " * 45 + b"\n", "missing, in every frame"),
        (b"\xff\xfe\x00", "header must be the frame count"),
    ],
)
def test_bad_ptd_raises_one_typed_error_naming_file_and_line(tmp_path, content, message):
    path = tmp_path / "bad.ptd"
    path.write_bytes(content)
    with pytest.raises(MotionFormatError, match=message) as caught:
        read_ptd(path)
    assert str(path) in str(caught.value)


def test_missing_file_is_a_typed_error(tmp_path):
    with pytest.raises(motionsynth.MotionsynthError, match="does not exist"):
        motionsynth.load(tmp_path / "nope.ptd")


def test_bml_file_names():
    assert parse_bml_name("x/ale_pt/ale_knock_an_10_fin.ptd") == {
        "subject": "ale",
        "action": "knock",
        "affect": "angry",
        "repetition": 10,
    }
    assert parse_bml_name("ale_jump_an_1_fin.ptd") is None  # unknown action
    assert parse_bml_name("ale_walk_xx_1_fin.ptd") is None  # unknown affect
    assert parse_bml_name("readme.ptd") is None


def test_writer_refuses_other_skeletons(tmp_path):
    from motionsynth import Skeleton

    two = Skeleton("two", ("a", "b"), (-1, 0), (0, 1))
    with pytest.raises(MotionFormatError, match="bml15"):
        motionsynth.save(Motion(np.zeros((2, 2, 3)), 60, two), tmp_path / "x.ptd")
    assert not list(tmp_path.iterdir())


VALID = ptd_bytes(np.round(np.random.default_rng(1).normal(0, 30, (4, 45)), 3))


@settings(max_examples=300, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(st.binary(max_size=400))
def test_fuzz_random_bytes_raise_only_format_errors(data):
    check_only_format_errors(data)


@settings(max_examples=300, deadline=None)
@given(st.lists(st.tuples(st.integers(0, len(VALID) - 1), st.binary(min_size=0, max_size=3)), min_size=1, max_size=6))
@example(edits=[(1206, b"E")])  # once made a coordinate of 1e45 inches: infinite as float32
def test_fuzz_mutated_files_raise_only_format_errors(edits):
    data = bytearray(VALID)
    for position, replacement in edits:
        position = min(position, len(data))
        data[position : position + 1] = replacement
    check_only_format_errors(bytes(data))


def check_only_format_errors(data: bytes) -> None:
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", MotionFormatWarning)
        try:
            motion = ptd_motion(data, "fuzz.ptd")
        except MotionFormatError:
            return
    assert motion.positions.shape[1:] == (15, 3) and np.isfinite(motion.positions).all()


def _one_second_ptd(path, frames=60):
    rng = np.random.default_rng(0)
    path.write_bytes(ptd_bytes(1.0 + rng.normal(0, 1, (frames, 45))))


def test_a_rate_in_the_name_that_contradicts_60_hz_is_a_warning(tmp_path):
    path = tmp_path / "s01_wave_30fps.ptd"
    _one_second_ptd(path)
    with pytest.warns(MotionFormatWarning, match=r"read at 60 Hz .* its name says 30 Hz; give --source-fps 30"):
        assert read_ptd(path).fps == 60
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        motion = motionsynth.load(path, fps=30)  # declared: agrees with the name, no warning
    assert motion.fps == 30 and motion.metadata["fps_source"] == "given"
    plain = tmp_path / "ale_walk_nu_10_fin.ptd"  # the library's names state no rate
    _one_second_ptd(plain)
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        assert read_ptd(plain).fps == 60


def test_a_sidecar_states_the_rate_and_a_contradicting_one_is_a_warning(tmp_path):
    path = tmp_path / "clip.ptd"
    _one_second_ptd(path)
    (tmp_path / "clip.json").write_text('{"fps": 120}')
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        motion = read_ptd(path)
    assert motion.fps == 120 and motion.metadata["fps_source"] == "sidecar"
    with pytest.warns(MotionFormatWarning, match=r"read at 60 Hz \(given\) but its sidecar clip.json says 120 Hz"):
        assert read_ptd(path, fps=60).fps == 60
    (tmp_path / "clip.json").write_text('{"rate": 120}')
    with pytest.raises(MotionFormatError, match='clip.json.*JSON with a positive "fps"'):
        read_ptd(path)
