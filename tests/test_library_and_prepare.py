import numpy as np
import pytest

import motionsynth
from motionsynth import DataError, LabelError, MotionsynthError
from motionsynth.data.library import read_library
from motionsynth.data.normalise import Normaliser
from motionsynth.data.prepare import PrepareOptions, load_prepared, prepare, save_prepared
from motionsynth.formats.ptd import format_ptd
from tests.helpers import recording


def write_tree(root, flat=False):
    items = [
        ("walk", "neutral", 0),
        ("knock", "angry", 0),
        ("walk", "sad", 1),
        ("lift", "happy", 1),
        ("throw", "neutral", 2),
    ]
    for action, affect, subject in items:
        m = recording(action, affect, subject)
        folder = root if flat else root / f"{m.subject}_pt"
        folder.mkdir(parents=True, exist_ok=True)
        code = {"neutral": "nu", "angry": "an", "sad": "sa", "happy": "ha"}[affect]
        (folder / f"{m.subject}_{action}_{code}_1_fin.ptd").write_bytes(format_ptd(m))
    return [recording(a, f, s) for a, f, s in items]


@pytest.mark.parametrize("flat", [False, True])
def test_reads_nested_and_flat_trees_with_labels(tmp_path, flat):
    expected = write_tree(tmp_path, flat)
    scan = read_library(tmp_path, progress=False)
    assert len(scan.motions) == 5 and not scan.skipped
    by_name = {(m.subject, m.labels["action"], m.labels["affect"]): m for m in scan.motions}
    for m in expected:
        got = by_name[(m.subject, m.labels["action"], m.labels["affect"])]
        np.testing.assert_allclose(got.positions, m.positions, atol=1e-5)
        assert got.metadata["repetition"] == 1


def test_filters_and_skip_reasons(tmp_path):
    motions = write_tree(tmp_path)
    folder = tmp_path / f"{motions[0].subject}_pt"
    (folder / "notes_fin.ptd").write_text("1\n")
    still = motions[0].with_positions(np.repeat(motions[0].positions[:1], 200, axis=0), gaps=None)
    (folder / f"{motions[0].subject}_knock_nu_2_fin.ptd").write_bytes(format_ptd(still))
    (folder / f"{motions[0].subject}_knock_nu_3_fin.ptd").write_bytes(
        format_ptd(motions[0].with_positions(motions[0].positions[300:330], gaps=None))
    )
    (folder / f"{motions[0].subject}_knock_nu_4_fin.ptd").write_text("1\n1 2 3\n")
    scan = read_library(tmp_path, progress=False)
    reasons = sorted(r.split(" ")[0] for _, r in scan.skipped)
    assert reasons == ["static", "too", "unparseable", "unreadable:"], scan.skipped
    assert any("line 2: expected 45 numbers" in r for _, r in scan.skipped)
    only = read_library(tmp_path, actions=["walk"], affects=["sad"], progress=False)
    assert [(m.labels["action"], m.labels["affect"]) for m in only.motions] == [("walk", "sad")]
    with pytest.raises(LabelError, match="unknown action 'jump'; valid actions: knock, lift, throw, walk"):
        read_library(tmp_path, actions=["jump"])
    with pytest.raises(LabelError, match="unknown subject 'zzz'"):
        read_library(tmp_path, subjects=["zzz"])


def test_missing_and_empty_folders(tmp_path):
    with pytest.raises(MotionsynthError, match="does not exist"):
        read_library(tmp_path / "nope")
    with pytest.raises(DataError, match="holds no .ptd files"):
        read_library(tmp_path)
    with pytest.raises(DataError, match="holds no motion files"):
        motionsynth.load_many(tmp_path)


def small_library():
    return [recording(a, f, s) for s in range(3) for a in ("walk", "knock") for f in ("neutral", "sad")]


def test_prepare_cuts_splits_normalises_and_round_trips(tmp_path):
    motions = small_library()
    test_subject = motions[-1].subject
    data = prepare(motions, PrepareOptions(test_subjects=(test_subject,), mirror=True), progress=False)
    assert data.windows.shape[1:] == (125, 15, 3)
    assert set(data.subjects[data.split == "test"]) == {test_subject}
    assert not any(data.labels["action"][data.split == "test"] == "") and data.manifest["test_subjects"] == [
        test_subject
    ]
    train = data.windows[data.split == "train"]
    np.testing.assert_allclose(data.normaliser.mean, Normaliser.fit(train).mean, atol=1e-6)  # train only
    assert not np.allclose(data.normaliser.mean, Normaliser.fit(data.windows).mean, atol=1e-4)
    counts = data.manifest["counts"]
    assert counts["train"]["action"]["walk"] > 0 and counts["test"]["windows"] == (data.split == "test").sum()
    assert data.manifest["data_source"] == "synthetic"
    out = save_prepared(data, tmp_path / "prepared")
    back = load_prepared(out)
    np.testing.assert_array_equal(back.windows, data.windows)
    np.testing.assert_array_equal(back.labels["affect"], data.labels["affect"])
    pairs = back.dataset("train", control=("action", "affect"))
    item = pairs[0]
    assert item["prior"].shape == (25, 45) and item["control"].shape == (4,)
    with pytest.raises(MotionsynthError, match="already exists"):
        save_prepared(data, out)


def test_prepare_errors_leave_nothing_behind(tmp_path):
    with pytest.raises(LabelError, match="unknown test subject 'zzz'"):
        prepare(small_library(), PrepareOptions(test_subjects=("zzz",)), progress=False)
    with pytest.raises(DataError, match="no windows could be cut"):
        prepare([recording("knock").with_positions(recording("knock").positions[:100], gaps=None)], progress=False)
    with pytest.raises(MotionsynthError, match="not a prepared data set"):
        load_prepared(tmp_path)
    assert list(tmp_path.iterdir()) == []


def test_prepared_folder_is_written_atomically(tmp_path, monkeypatch):
    data = prepare(small_library(), progress=False)
    monkeypatch.setattr(
        "motionsynth.data.prepare.json.dumps", lambda *a, **k: (_ for _ in ()).throw(OSError("disk full"))
    )
    with pytest.raises(OSError, match="disk full"):
        save_prepared(data, tmp_path / "prepared")
    assert list(tmp_path.iterdir()) == []  # no partial folder, no temporary left behind
    monkeypatch.undo()
    again = load_prepared(save_prepared(data, tmp_path / "prepared"))  # nothing in the way of a retry
    np.testing.assert_array_equal(again.windows, data.windows)
    np.testing.assert_array_equal(again.recordings, data.recordings)


def test_prepare_and_info_say_what_was_left_out_and_why(tmp_path, capsys):
    from motionsynth.cli.main import main

    motions = write_tree(tmp_path / "lib")
    folder = tmp_path / "lib" / f"{motions[0].subject}_pt"
    for rep, frames in ((2, 100), (3, 150)):  # 100 and 150 frames at 60 Hz: 50 and 75 frames at 30 Hz
        short = motions[0].with_positions(motions[0].positions[:frames], gaps=None)
        (folder / f"{motions[0].subject}_knock_nu_{rep}_fin.ptd").write_bytes(format_ptd(short))
    (folder / f"{motions[0].subject}_knock_nu_4_fin.ptd").write_text("1\n1 2 3\n")
    assert main(["data", "prepare", str(tmp_path / "lib"), "--out", str(tmp_path / "p")]) == 0
    out = capsys.readouterr().out
    assert ('left out 3 of 8 motions: 2 x "N frames is too short for a N-frame window"; 1 x "unreadable: FILE, '
            'line N: expected N numbers (N joints x N), found N" (reasons per file: ') in out, out  # fmt: skip
    assert main(["data", "info", str(tmp_path / "lib")]) == 0
    assert 'left out 1 of 8 motions: 1 x "unreadable: FILE, line N' in capsys.readouterr().out


def test_progress_shows_in_a_log_as_plain_lines():
    import io

    from motionsynth.core.progress import Bar

    log = io.StringIO()  # not a terminal: lines, not a bar
    bar = Bar(40, "segmenting", "motion", stream=log, min_seconds=0.0)
    for _ in range(40):
        bar.update()
    lines = log.getvalue().splitlines()
    assert lines[-1].startswith("segmenting: 100% (motion 40), ") and lines[-1].endswith("s to go")
    assert 15 <= len(lines) <= 21 and "\r" not in log.getvalue()  # about one line per 5 %
    quiet = io.StringIO()
    bar = Bar(40, "segmenting", "motion", stream=quiet)  # a quick step prints nothing
    for _ in range(40):
        bar.update()
    assert quiet.getvalue() == ""


def test_a_ptd_folder_takes_a_declared_rate_and_other_names_through_a_pattern(tmp_path):
    from motionsynth.data.library import scan_motions

    write_tree(tmp_path / "bml")
    motions, skipped, _ = scan_motions(tmp_path / "bml", read_options={"fps": 30}, progress=False)
    assert len(motions) == 5 and not skipped and {m.fps for m in motions} == {30.0}
    other = tmp_path / "other"  # PTD files of a data set with its own subject ids and actions
    other.mkdir()
    for subject, action in (("s01", "wave"), ("s02", "bow")):
        (other / f"{subject}_{action}_1.ptd").write_bytes(format_ptd(recording("walk", "neutral", 0)))
    motions, skipped, _ = scan_motions(other, pattern="{subject}_{action}_{rep}", progress=False)
    assert sorted((m.subject, m.labels["action"]) for m in motions) == [("s01", "wave"), ("s02", "bow")]
    assert motions[0].metadata["rep"] == "1"


def test_a_clip_shorter_than_a_window_is_left_out_or_held_to_fill_one():
    from motionsynth.data.segment import windows

    clip = recording("knock", "neutral", 0).with_positions(recording("knock", "neutral", 0).positions[100:130])
    with pytest.raises(DataError, match="30 frames is too short for a 50-frame window"):
        windows(clip, length=50)
    (held,) = windows(clip, length=50, pad="hold")
    assert held.num_frames == 50 and (held.metadata["padded_before"], held.metadata["padded_after"]) == (10, 10)
    np.testing.assert_array_equal(held.positions[10:40], clip.positions)
    np.testing.assert_array_equal(held.positions[:10], np.repeat(clip.positions[:1], 10, axis=0))
    np.testing.assert_array_equal(held.positions[40:], np.repeat(clip.positions[-1:], 10, axis=0))
    with pytest.raises(DataError, match="4 needed to pad"):
        windows(clip.with_positions(clip.positions[:3]), length=50, pad="hold")


@pytest.mark.parametrize("flag, value", [("--window", "0"), ("--window", "-5"), ("--stride", "0")])
def test_a_window_that_cannot_be_is_one_line_and_nothing_is_written(tmp_path, capsys, flag, value):
    from motionsynth.cli.main import main

    write_tree(tmp_path / "lib")
    assert main(["data", "prepare", str(tmp_path / "lib"), "--out", str(tmp_path / "p"), f"{flag}={value}"]) == 2
    assert f"got window {value if flag == '--window' else 125}" in capsys.readouterr().err
    assert not (tmp_path / "p").exists()
