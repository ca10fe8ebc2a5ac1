"""CSV tables: our export reads back, other names through a joint map, dropped frames, errors."""

import numpy as np
import pytest

import motionsynth
from motionsynth import BML15, MotionFormatError
from motionsynth.formats.csvtable import format_csv, read_csv
from tests.helpers import recording

MIXAMO = {"head": "Head", "neck": "Neck", "pelvis": "Hips", "left_shoulder": "LeftArm", "left_elbow": "LeftForeArm",
          "left_wrist": "LeftHand", "right_shoulder": "RightArm", "right_elbow": "RightForeArm", "right_wrist": "RightHand",
          "left_hip": "LeftUpLeg", "left_knee": "LeftLeg", "left_ankle": "LeftFoot", "right_hip": "RightUpLeg",
          "right_knee": "RightLeg", "right_ankle": "RightFoot"}  # fmt: skip


@pytest.fixture(scope="module")
def walk():
    return recording("walk", "neutral", 0)


def test_our_export_reads_back(walk, tmp_path):
    motionsynth.save(walk, tmp_path / "w.csv")
    back = motionsynth.load(tmp_path / "w.csv")
    assert back.skeleton == BML15 and back.fps == walk.fps and back.num_frames == walk.num_frames
    np.testing.assert_allclose(back.positions, walk.positions, atol=1e-6)  # six decimals of a metre
    assert back.gaps is None and "resampled" not in back.metadata


def other_table(walk, names, scale=1.0, y_up=False, time=True):
    p = walk.positions.astype(np.float64) * scale
    if y_up:  # Z up -> Y up: (x, y, z) -> (x, z, -y)
        p = np.stack([p[..., 0], p[..., 2], -p[..., 1]], axis=-1)
    header = (["t"] if not time else ["time"]) + [f"{n}.{a.upper()}" for n in names for a in "xyz"]
    first = np.arange(walk.num_frames) / walk.fps if time else np.arange(walk.num_frames)
    rows = np.column_stack([first, p.reshape(walk.num_frames, -1)])
    return ",".join(header) + "\n" + "\n".join(",".join(f"{v:.9f}" for v in r) for r in rows) + "\n"


def test_other_names_units_and_axes_through_a_joint_map(walk, tmp_path):
    names = [f"J{i}" for i in range(15)]
    (tmp_path / "j.csv").write_text(other_table(walk, names, scale=1000.0, y_up=True, time=False))
    (tmp_path / "map.toml").write_text("\n".join(f'{j} = "J{i}"' for i, j in enumerate(BML15.joint_names)))
    with pytest.raises(MotionFormatError, match="has no time_s column, so its frame rate is unknown: pass fps"):
        read_csv(tmp_path / "j.csv")
    back = read_csv(tmp_path / "j.csv", fps=60.0, joint_map=tmp_path / "map.toml", up="y", unit="mm")
    assert back.skeleton == BML15 and back.metadata["joint_map"]["head"] == "J0"
    np.testing.assert_allclose(back.positions, walk.positions, atol=1e-5)
    # a rig the built-in map knows needs no joint map: Mixamo-style names, mapped by load(skeleton=...)
    (tmp_path / "m.csv").write_text(other_table(walk, [MIXAMO[j] for j in BML15.joint_names]))
    mapped = motionsynth.load(tmp_path / "m.csv", skeleton="bml15")
    np.testing.assert_allclose(mapped.positions, walk.positions, atol=1e-6)
    assert mapped.fps == pytest.approx(60.0)


def test_dropped_frames_are_resampled_and_marked_as_gaps(walk, tmp_path):
    lines = format_csv(walk).splitlines()
    kept = lines[:101] + lines[111:]  # frames 100-109 dropped (line 1 is the header)
    (tmp_path / "d.csv").write_text("\n".join(kept) + "\n")
    back = read_csv(tmp_path / "d.csv")
    assert back.fps == walk.fps and back.num_frames == walk.num_frames
    assert back.metadata["resampled"] == {"from_frames": walk.num_frames - 10, "missing_frames": 10}
    frames_with_gaps = np.flatnonzero(back.gaps.any(axis=1))
    assert frames_with_gaps.tolist() == list(range(100, 110)) and back.gaps[100:110].all()
    # elsewhere the samples themselves (times are written to 1 microsecond, hence 1e-5 m)
    np.testing.assert_allclose(back.positions[:100], walk.positions[:100], atol=1e-5)
    np.testing.assert_allclose(back.positions[110:], walk.positions[110:], atol=1e-5)
    line = np.linspace(0, 1, 12)[1:-1, None, None]
    between = walk.positions[99] * (1 - line) + walk.positions[110] * line  # linear across the hole
    np.testing.assert_allclose(back.positions[100:110], between, atol=1e-5)


def test_bad_tables_are_one_clear_error(walk, tmp_path):
    text = format_csv(walk)
    cases = {
        "no_z.csv": (text.replace("head_z", "head_w"), "joints without all of _x, _y, _z: head"),
        "back.csv": (text.replace("\n3,0.050000,", "\n3,0.010000,"), "line 5: time_s must increase"),
        "words.csv": (text.replace("\n2,", "\n2,x", 1), "line 4: not all values are numbers"),
        "short.csv": (text.split("\n")[0] + "\n1,2\n", "line 2: 2 values, the header has 47"),
    }
    for name, (content, message) in cases.items():
        (tmp_path / name).write_text(content)
        with pytest.raises(MotionFormatError, match=message):
            read_csv(tmp_path / name)
    (tmp_path / "good.csv").write_text(text)
    with pytest.raises(MotionFormatError, match="joint map names columns the table lacks: nose"):
        read_csv(tmp_path / "good.csv", joint_map={"head": "nose"})
    with pytest.raises(MotionFormatError, match="joint map gives no column for neck"):
        read_csv(tmp_path / "good.csv", joint_map={"head": "head"})


def test_a_folder_of_csv_files_gets_labels_from_names_and_a_table(walk, tmp_path, capsys):
    from motionsynth.cli.main import main

    for name in ("p1_wave_1", "p2_wave_1", "p1_jump_2"):
        motionsynth.save(walk, tmp_path / f"{name}.csv")
    assert main(["data", "info", str(tmp_path), "--pattern", "{subject}_{action}_{rep}", "--json"]) == 0
    info = __import__("json").loads(capsys.readouterr().out)
    assert info["label_counts"]["action"] == {"jump": 1, "wave": 2} and info["subjects"] == ["p1", "p2"]
    (tmp_path / "labels.csv").write_text("file,subject,action,affect\np1_jump_2.csv,p9,hop,sad\n")
    motions = motionsynth.load_many(tmp_path)  # the table alone labels its file; the others have none
    labelled = [m for m in motions if m.labels]
    assert [(m.subject, m.labels) for m in labelled] == [("p9", {"action": "hop", "affect": "sad"})]
    (tmp_path / "labels.csv").write_text("name,action\nx,y\n")
    assert main(["data", "info", str(tmp_path)]) == 2
    assert "labels.csv: a labels table needs columns file, subject, action" in capsys.readouterr().err


def test_reading_options_on_the_command_line(walk, tmp_path, capsys):
    from motionsynth.cli.main import main

    names = [f"J{i}" for i in range(15)]
    folder = tmp_path / "tables"
    folder.mkdir()
    (folder / "p1_wave_1.csv").write_text(other_table(walk, names, scale=1000.0, y_up=True, time=False))
    (tmp_path / "map.toml").write_text("\n".join(f'{j} = "J{i}"' for i, j in enumerate(BML15.joint_names)))
    args = ["data", "info", str(folder), "--pattern", "{subject}_{action}_{rep}", "--json"]
    assert main(args) == 2 and "has no time_s column, so its frame rate is unknown: pass fps" in capsys.readouterr().err
    options = ["--source-fps", "60", "--joint-map", str(tmp_path / "map.toml"), "--up", "y", "--unit", "mm"]
    assert main([*args, "--joint-map", str(tmp_path / "nope.toml")]) == 2  # checked even where no file needs it
    assert "--joint-map" in (err := capsys.readouterr().err) and "nope.toml does not exist" in err
    assert main([*args, *options]) == 0
    info = __import__("json").loads(capsys.readouterr().out)
    assert info["fps"] == [60.0] and info["label_counts"]["action"] == {"wave": 1}
    back = motionsynth.load(folder / "p1_wave_1.csv", fps=60, joint_map=tmp_path / "map.toml", up="y", unit="mm")
    np.testing.assert_allclose(back.positions, walk.positions, atol=1e-5)
    with pytest.raises(motionsynth.MotionsynthError, match="unknown reading option 'speed'"):
        motionsynth.load(folder / "p1_wave_1.csv", speed=2)
