"""``motionsynth compare``: the scoreboard end to end on the smoke preset."""

import json
import os
import re
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from motionsynth import ConfigError
from motionsynth.workflows.compare import compare, presets
from tests.helpers import in_process

REPO = Path(__file__).resolve().parents[1]
ROLLOUT_KEYS = {
    "bone_error_1_5s", "bone_error_25_30s", "bone_error_max_per_second", "acceleration_25_30s_over_real",
    "energy_25_30s_over_real", "foot_skating", "foot_skating_over_real", "npss_0_5s", "npss_25_30s",
    "npss_late_over_early", "npss_late_over_early_90", "seam_jump_over_real_step", "chunk_locked_share", "chunk_locked_over_real", "frozen",
    "bend_share_20_30s", "lean_share_20_30s",
    "exploding",
}  # fmt: skip


def cli(*args):
    env = dict(os.environ, PYTHONPATH=str(REPO / "src"))
    return subprocess.run(
        [sys.executable, "-m", "motionsynth", *args], capture_output=True, text=True, env=env, timeout=600
    )


@pytest.fixture(scope="module")
def board(tmp_path_factory):
    out = tmp_path_factory.mktemp("compare") / "smoke"
    result = cli("compare", "--preset", "smoke", "--out", str(out))
    assert result.returncode == 0, result.stderr[-2000:]
    return out, json.loads((out / "scoreboard.json").read_text()), result.stdout


def test_every_model_is_measured_on_the_same_held_out_subjects(board):
    out, data, stdout = board
    assert list(data["models"]) == ["paper", "improved", "lstm"]
    assert data["data"]["test_subjects"] and data["data"]["synthetic"]
    assert 0.0 <= data["evaluator"]["accuracy_on_held_out_real"] <= 1.0
    for name, scores in data["models"].items():
        s = scores["short_horizon"]
        assert s["fid_set_size"] == data["data"]["test_windows"] // 2
        assert s["fid_over_floor"] == pytest.approx(s["fid"]["mean"] / s["fid_floor"]["mean"])
        # one floor for everyone: the same splits of the same real clips
        assert s["fid_floor"]["mean"] == data["models"]["paper"]["short_horizon"]["fid_floor"]["mean"]
        cas, reference = scores["classification_accuracy_score"], data["cas_reference"]
        assert cas["classifiers"] == len(reference["seeds"]) == data["preset"]["cas_classifiers"] == 2
        assert cas["score"] == pytest.approx(cas["accuracy"] / reference["accuracy"])  # means of two classifiers each
        assert cas["accuracy"] == pytest.approx(np.mean(cas["accuracy_per_classifier"]))
        assert reference["accuracy"] == pytest.approx(np.mean(reference["accuracy_per_classifier"]))
        pairs = zip(cas["accuracy_per_classifier"], reference["accuracy_per_classifier"], strict=True)
        assert cas["score_per_classifier"] == pytest.approx([a / r for a, r in pairs])
        confusion = cas["confusion"]  # each real action's clips as the generated-trained classifiers take them
        assert list(confusion) == list(cas["per_action_recall"])
        for action, row in confusion.items():
            assert list(row) == list(confusion) and sum(row.values()) == pytest.approx(1.0)
            assert row[action] == pytest.approx(cas["per_action_recall"][action])  # the diagonal: the recall
        assert set(scores["rollouts"]) == {"knock", "lift", "throw", "walk"}
        for action, r in scores["rollouts"].items():
            assert ROLLOUT_KEYS <= set(r), (name, action)
            assert 0.0 <= r["bend_share_20_30s"] <= 1.0 and 0.0 <= r["lean_share_20_30s"] <= 1.0
            low, high = r["npss_late_over_early_90"]
            assert 0.0 < low < high, (name, action)  # the bootstrap's spread over the rollouts
    real = data["real"]  # lifts bend to the floor, walks never do
    assert real["lift"]["bend_share"] > max(real["knock"]["bend_share"], real["walk"]["bend_share"])
    assert real["walk"]["bend_share"] == real["walk"]["lean_share"] == 0.0
    improved = data["models"]["improved"]["rollouts"]
    assert all(r["bone_error_max_per_second"] < 1e-3 for r in improved.values())  # exact by construction
    paper = data["models"]["paper"]["rollouts"]
    assert any(r["bone_error_max_per_second"] > 0.01 for r in paper.values())  # positions drift freely
    assert "[5/5] scoreboard" in stdout


def test_report_and_pictures_are_written(board):
    out, data, _ = board
    text = (out / "scoreboard.md").read_text()
    for name in data["models"]:
        assert f"| {name} |" in text
    lift = data["models"]["improved"]["rollouts"]["lift"]
    low, high = lift["npss_late_over_early_90"]
    assert f"{lift['npss_late_over_early']:.2f}" in text and f"({low:.2f}-{high:.2f})" in text
    assert "SYNTHETIC" in text and "floor" in text
    throws = data["models"]["lstm"]["classification_accuracy_score"]["confusion"]["throw"]
    assert "| real action | taken for knock | taken for lift |" in text
    assert "| lstm | throw | " + " | ".join(f"{v:.2f}" for v in throws.values()) + " |" in text
    for action, picture in data["pictures"].items():
        assert (out / picture).stat().st_size > 10_000, action


def test_a_folder_measured_before_a_measure_existed_still_gets_its_report(board, tmp_path):
    from motionsynth.workflows.scoreboard_report import write_markdown

    _, data, _ = board
    old = json.loads(json.dumps(data))
    for r in old["models"]["paper"]["rollouts"].values():
        del r["bend_share_20_30s"], r["lean_share_20_30s"], r["npss_late_over_early_90"]  # an older version's
    for real in old["real"].values():
        del real["bend_share"], real["lean_share"]
    for scores in old["models"].values():
        del scores["classification_accuracy_score"]["confusion"]
    text = write_markdown(tmp_path / "scoreboard.md", old).read_text()
    rows = [line for line in text.splitlines() if re.search(r"\| (True|False) \| (True|False) \|$", line)]
    paper = [row for row in rows if row.startswith("| paper |")]
    assert len(paper) == 4 and all(re.search(r"\| - \| - \| \w+ \| \w+ \|$", row) for row in paper)
    assert not any(re.search(r"\| - \| - \| \w+ \| \w+ \|$", row) for row in rows if row.startswith("| lstm |"))
    assert "share that bends - and leans -" in text and "taken for knock" not in text  # no confusion: no table


def test_a_second_run_reads_every_stage_back(board):
    out, data, _ = board
    again = compare(out, preset="smoke", progress=False)
    assert again["models"] == data["models"]


def test_bad_input_is_one_line(tmp_path):
    result = cli("compare", "--preset", "smoke", "--out", str(tmp_path / "x"), "--models", "paper,nope")
    assert result.returncode == 2 and "unknown model 'nope'" in result.stderr and "Traceback" not in result.stderr
    result = in_process(
        "compare", "--preset", "smoke", "--out", str(tmp_path / "y"), "--data", str(tmp_path / "missing")
    )
    assert result.returncode == 2 and "does not exist" in result.stderr
    assert not (tmp_path / "y").exists()
    (tmp_path / "file.npz").write_bytes(b"x")
    result = in_process(
        "compare", "--preset", "smoke", "--out", str(tmp_path / "w"), "--data", str(tmp_path / "file.npz")
    )
    assert result.returncode == 2 and "file.npz" in result.stderr and "Traceback" not in result.stderr
    assert not (tmp_path / "w").exists()  # unreadable data leave nothing behind
    result = in_process("compare", "--preset", "smoke", "--out", str(tmp_path / "v"), "--set", "improved=3")
    assert result.returncode == 2 and "MODEL:key=value" in result.stderr and "Traceback" not in result.stderr
    result = in_process("compare", "--preset", "smoke", "--out", str(tmp_path / "s"), "--seed-frames", "0")
    assert (
        result.returncode == 2
        and "--window 125 with --seed-frames 0" in result.stderr
        and not (tmp_path / "s").exists()
    )
    result = in_process("compare", "--preset", "huge", "--out", str(tmp_path / "z"))
    assert result.returncode == 2 and "smoke" in result.stderr


def test_presets_are_data_and_name_the_default_models():
    table = presets()
    assert set(table) == {"smoke", "quick", "full"}
    assert list(table["quick"].models) == ["paper", "improved", "lstm"]
    assert table["quick"].budget_seconds > 0
    with pytest.raises(ConfigError, match="unknown compare preset"):
        compare("/nonexistent/never", preset="nope")


def test_data_may_be_a_prepared_folder(board, tmp_path):
    out, data, _ = board
    again = compare(tmp_path / "other", preset="smoke", data=out / "prepared", models=["improved"], progress=False)
    assert list(again["models"]) == ["improved"] and not again["data"]["synthetic"]
    assert again["data"]["test_windows"] == data["data"]["test_windows"]
    assert not (tmp_path / "other" / "prepared").exists()  # trained on the given folder itself


def test_a_variant_is_one_more_model_of_the_same_run(board, tmp_path):
    out, _, _ = board
    again = compare(
        tmp_path / "variants", preset="smoke", data=out / "prepared", models=["improved"],
        variants=["improved-detail=improved"], overrides=["improved-detail:model.detail=2"], progress=False,
    )  # fmt: skip
    assert list(again["models"]) == ["improved", "improved-detail"]
    details = {n: json.loads((tmp_path / "variants" / r / "config.json").read_text())["model"]["detail"]
               for n, r in again["runs"].items()}  # fmt: skip
    assert details == {"improved": 0, "improved-detail": 2}
    assert again["models"]["improved-detail"]["rollouts"]["walk"]["bone_error_max_per_second"] < 1e-3
    for bad, words in (("x=nope", "NAME=MODEL"), ("improved=improved", "already compared"), ("a b=paper", "NAME")):
        result = cli("compare", "--preset", "smoke", "--out", str(tmp_path / "bad"), "--variant", bad)
        assert result.returncode == 2 and words in result.stderr and "Traceback" not in result.stderr
        assert not (tmp_path / "bad").exists()


def test_seeds_train_every_model_once_per_seed_and_sum_them_up(board, tmp_path):
    out, _, _ = board
    again = compare(tmp_path / "seeds", preset="smoke", data=out / "prepared", models=["improved"], seeds=[0, 3],
                    progress=False)  # fmt: skip
    names = ["improved-seed0", "improved-seed3"]
    assert list(again["models"]) == names
    trained = [json.loads((tmp_path / "seeds" / again["runs"][n] / "config.json").read_text()) for n in names]
    assert [c["train"]["seed"] for c in trained] == [0, 3]
    summary = again["seeds"]["models"]["improved"]
    assert again["seeds"]["seeds"] == [0, 3] and summary["runs"] == names
    cas = [again["models"][n]["classification_accuracy_score"]["score"] for n in names]
    assert summary["cas"]["values"] == cas and summary["cas"]["mean"] == pytest.approx(sum(cas) / 2)
    assert summary["cas"]["min"] == min(cas) and summary["cas"]["max"] == max(cas)
    fid = [again["models"][n]["short_horizon"]["fid_over_floor"] for n in names]
    assert summary["fid_over_floor"]["mean"] == pytest.approx(sum(fid) / 2)
    markdown = (tmp_path / "seeds" / "scoreboard.md").read_text()
    for name, missed in zip(names, summary["goals_missed"]["per_run"]):  # the ✗ of that run's rows
        marks = sum(line.count("✗") for line in markdown.splitlines() if line.startswith(f"| {name} |"))
        assert len(missed) == marks > 0
    assert "## Over training seeds 0, 3" in markdown
    for bad, words in ((["--seeds", "0,0"], "distinct"), (["--seeds", "a"], "whole numbers"),
                       (["--seeds", "0,1", "--set", "improved:train.seed=2"], "drop --set improved:train.seed")):  # fmt: skip
        result = in_process(
            "compare", "--preset", "smoke", "--out", str(tmp_path / "bad"), "--models", "improved", *bad
        )
        assert result.returncode == 2 and words in result.stderr and "Traceback" not in result.stderr, result.stderr
        assert not (tmp_path / "bad").exists()


def test_short_clips_with_a_window_and_seed_of_their_own(tmp_path):
    """1-2 s clips at 30 fps, 5 made-up actions; `--window 40 --seed-frames 10 --pad hold`: each
    clip shorter than the window is held still to fill one, and every model is fitted to a
    10-frame seed with three 10-frame chunks."""
    import motionsynth
    from tests.helpers import short_clips

    clips = short_clips(["a", "b", "c", "d", "e"], subjects=5, repetitions=2, seconds=(1, 2))
    motionsynth.save(clips, tmp_path / "mine.npz")
    out = tmp_path / "c"
    result = cli("compare", "--preset", "smoke", "--data", str(tmp_path / "mine.npz"), "--window", "40",
                 "--seed-frames", "10", "--pad", "hold", "--window-mode", "slide", "--out", str(out))  # fmt: skip
    assert result.returncode == 0, result.stderr[-2000:]
    from motionsynth.data.prepare import load_prepared

    prepared = load_prepared(out / "prepared")
    assert prepared.windows.shape[1] == 40 and not prepared.manifest["skipped"]
    assert len(set(prepared.recordings.tolist())) == len(clips)  # the clips under 40 frames too
    for name in ("paper", "improved", "lstm"):
        config = json.loads(
            (out / json.loads((out / "models" / name / "done.json").read_text())["run"] / "config.json").read_text()
        )
        assert (config["model"]["prior"], config["model"]["future"], config["train"]["rollout_chunks"]) == (10, 10, 3)
    assert set(json.loads((out / "scoreboard.json").read_text())["models"]["improved"]["rollouts"]) == set("abcde")
    # a continuation of one chunk holds no block of the chunk-locked share: reported as absent, not a crash
    result = cli("compare", "--preset", "smoke", "--models", "improved", "--data", str(tmp_path / "mine.npz"),
                 "--window", "40", "--seed-frames", "20", "--pad", "hold", "--out", str(tmp_path / "one"))  # fmt: skip
    assert result.returncode == 0, result.stderr[-2000:]
    board = json.loads((tmp_path / "one" / "scoreboard.json").read_text())
    assert board["real"]["a"]["chunk_locked_share"] is None
    assert board["models"]["improved"]["rollouts"]["a"]["chunk_locked_over_real"] is None
    result = cli("compare", "--preset", "smoke", "--data", str(tmp_path / "mine.npz"), "--window", "30",
                 "--seed-frames", "20", "--out", str(tmp_path / "d"))  # fmt: skip
    assert result.returncode == 2 and "at least twice the seed" in result.stderr and not (tmp_path / "d").exists()


def test_the_real_trained_side_of_the_score_is_cached_under_the_evaluators_key(board, tmp_path):
    from motionsynth.data.prepare import load_prepared
    from motionsynth.evaluation.recogniser import evaluator_of
    from motionsynth.workflows.compare import _cas_reference

    out, data, _ = board
    p = presets()["smoke"]
    prepared = load_prepared(out / "prepared")
    test, train = prepared.select("test"), prepared.select("train")
    evaluator = evaluator_of(prepared, train, test, "action", 25, p.classifier, tmp_path)
    assert evaluator.key == data["evaluator"]["cache_key"]
    reference = _cas_reference(prepared, train, test, 25, evaluator, p, tmp_path)
    assert reference == data["cas_reference"]  # trained again here: the same classifiers, the same numbers
    path = tmp_path / f"cas-reference-{evaluator.key}-2.json"
    path.write_text(json.dumps({**reference, "accuracy": 0.125}))
    assert _cas_reference(prepared, train, test, 25, evaluator, p, tmp_path)["accuracy"] == 0.125  # read back
    path.write_text("{not json")
    assert _cas_reference(prepared, train, test, 25, evaluator, p, tmp_path) == reference  # unreadable: trained again
