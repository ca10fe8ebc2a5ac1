"""`motionsynth reproduce --preset smoke` end to end: every stage, the report, leakage, resuming."""

import json
import os
import shutil
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from motionsynth.cli.main import main
from motionsynth.core.errors import ConfigError
from motionsynth.data.prepare import load_prepared
from motionsynth.evaluation.protocols import kfold
from motionsynth.training.checkpoint import checkpoints
from motionsynth.workflows.reproduce import PRESETS, evaluate_run, reproduce
from tests.helpers import free_port

PAPER_ROWS = ("real", "real + Attention WGAN-GP", "real + LSTM", "Attention WGAN-GP only", "LSTM only")


@pytest.fixture(scope="module")
def smoke(tmp_path_factory):
    out = tmp_path_factory.mktemp("reproduce")
    return out, reproduce(out, preset="smoke", progress=False)


def test_report_has_every_part(smoke):
    out, results = smoke
    for name in ("report.md", "report.html", "results.json"):
        assert (out / name).stat().st_size > 1000
    md = (out / "report.md").read_text()
    assert "The data are SYNTHETIC" in md
    for protocol in ("LOSO", "Stratified k-fold"):
        for row in PAPER_ROWS:
            assert f"| {protocol} | {row} |" in md, (protocol, row)
    assert "(92 ± 7)" in md  # the paper's number beside ours
    html = (out / "report.html").read_text()
    assert html.count("data:image/png;base64,") >= 4 and "http" not in html.split("<body>")[1]
    saved = json.loads((out / "results.json").read_text())
    f1 = saved["classification"]["loso"]["sets"]["real+attention@10%"]["f1_by_class"]["walk"]
    assert 0 <= f1["mean"] <= 100 and f1["std"] >= 0
    assert saved["classification"]["loso"]["wilcoxon"]["real+lstm@20% vs real@20%"]["p"] <= 1.0
    assert len(saved["classification"]["loso"]["sets"]["real"]["macro_f1"]) == 6  # one per subject
    standard = saved["evaluation"]["models"]["attention"]["standard"]
    assert standard["generated"]["fid"]["n"] == PRESETS["smoke"].repetitions
    assert np.isfinite(standard["real"]["fid_real_vs_real"]["mean"])
    curves = saved["evaluation"]["models"]["lstm"]["curves"]
    assert len(curves["angle_error_deg"]) == 70 and len(curves["position_error_m"]) == 100
    rollouts = saved["evaluation"]["models"]["attention"]["rollouts"]
    assert set(rollouts) == {"10s", "30s"} and all(r["finite"] for r in rollouts.values())
    assert (out / rollouts["30s"]["pose_strip"]).is_file()
    assert set(saved["models"]) == {"attention", "lstm", "no-attention"}


def test_no_generator_saw_its_folds_test_data(smoke):
    out, results = smoke
    data = load_prepared(out / "data" / "prepared")
    for key in results["models"]:
        for fold in results["classification"]["loso"]["folds"]:
            g = load_prepared(out / "generators" / "loso" / key / f"fold-{fold['generator_fold']}" / "prepared")
            assert fold["name"] not in set(g.subjects[g.split == "train"].tolist())
        folds, _ = kfold(data.labels["action"], PRESETS["smoke"].kfold, PRESETS["smoke"].generator_folds)
        for fold in folds:
            g = load_prepared(out / "generators" / "kfold" / key / f"fold-{fold.generator}" / "prepared")
            assert g.split[fold.test].tolist() == ["test"] * len(fold.test)
            np.testing.assert_array_equal(g.windows[fold.test], data.windows[fold.test])  # same windows


def test_resumes_where_it_stopped(smoke, tmp_path):
    out, results = smoke
    copy = tmp_path / "copy"
    shutil.copytree(out, copy)
    # interrupt: one generator mid-training (last checkpoint gone, not marked done), one protocol unscored
    folder = copy / "generators" / "kfold" / "attention" / "fold-1"
    (folder / "done.json").unlink()
    run = next((folder / "runs").iterdir())
    checkpoints(run)[-1].unlink()
    (copy / "classify" / "kfold.json").unlink()
    (copy / "metrics.json").unlink()
    again = reproduce(copy, preset="smoke", progress=False)
    assert (folder / "done.json").is_file() and len(list((folder / "runs").iterdir())) == 1  # resumed, not new
    assert again["classification"] == json.loads(json.dumps(results["classification"]))
    with pytest.raises(ConfigError, match="other settings"):
        reproduce(copy, preset="fast", progress=False)


def test_evaluate_one_run(smoke, tmp_path, capsys):
    out, _ = smoke
    run = next((out / "generators" / "loso" / "attention" / "fold-0" / "runs").iterdir())
    result = evaluate_run(run, repetitions=2, progress=False)
    assert result["standard"]["generated"]["fid"]["n"] == 2 and "foot_skating_m_per_s" in result["per_action"]["walk"]
    assert main(["evaluate", "--run", str(run), "--repetitions", "2", "--out", str(tmp_path / "m.json")]) == 0
    assert json.loads((tmp_path / "m.json").read_text())["run"] == str(run)
    assert "FID" in capsys.readouterr().out
    from motionsynth.data.prepare import load_prepared, save_prepared, subset

    own = load_prepared(json.loads((run / "data.json").read_text())["prepared"])
    no_test = save_prepared(subset(own, np.arange(len(own.windows))), tmp_path / "no-test")
    assert main(["evaluate", "--run", str(run), "--data", str(no_test), "--out", str(tmp_path / "x.json")]) == 2
    assert "holds no held-out (test) windows" in capsys.readouterr().err and not (tmp_path / "x.json").exists()


def test_bad_input_is_one_line(tmp_path, capsys):
    with pytest.raises(SystemExit) as stopped:  # argparse: the choices are listed in --help too
        main(["reproduce", "--preset", "huge", "--out", str(tmp_path / "r")])
    assert stopped.value.code == 2
    err = capsys.readouterr().err
    assert "invalid choice: 'huge'" in err and "smoke" in err and "paper" in err
    assert main(["reproduce", "--out", str(tmp_path / "no" / "such" / "r")]) == 2
    assert "does not exist" in capsys.readouterr().err
    assert main(["reproduce", "--data", str(tmp_path / "nothing"), "--out", str(tmp_path / "r")]) == 2
    assert "is not a folder" in capsys.readouterr().err
    assert main(["evaluate", "--run", str(tmp_path), "--out", str(tmp_path / "m.json")]) == 2
    assert "not a run folder" in capsys.readouterr().err
    assert not (tmp_path / "m.json").exists() and not (tmp_path / "r").exists()


def test_torchrun_spreads_generators_and_classifiers_over_ranks(smoke, tmp_path):
    out, results = smoke
    port = str(free_port())
    result = subprocess.run(
        [sys.executable, "-m", "torch.distributed.run", "--nproc-per-node", "2", "--master-port", port,
         "-m", "motionsynth", "reproduce", "--preset", "smoke", "--out", str(tmp_path / "r")],
        env=dict(os.environ, PYTHONPATH=str(Path(__file__).resolve().parents[1] / "src"), OMP_NUM_THREADS="1"),
        capture_output=True, text=True, timeout=600,
    )  # fmt: skip
    assert result.returncode == 0, result.stderr[-3000:]
    ranks = {json.loads(p.read_text())["rank"] for p in (tmp_path / "r" / "generators").rglob("done.json")}
    assert ranks == {0, 1}
    assert {p.name for p in (tmp_path / "r" / "classify" / "parts").iterdir()} >= {"loso-0.npz", "loso-1.npz"}
    spread = json.loads((tmp_path / "r" / "results.json").read_text())
    for protocol in ("loso", "kfold"):
        assert spread["classification"][protocol]["folds"] == results["classification"][protocol]["folds"]
        assert set(spread["classification"][protocol]["sets"]) == set(results["classification"][protocol]["sets"])
