"""`motionsynth reproduce --preset smoke` end to end: every stage, the report, leakage, resuming."""

import json
import os
import re
import shutil
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from motionsynth.cli.main import main
from motionsynth.core.errors import ConfigError
from motionsynth.data.prepare import load_prepared
from motionsynth.data.synthetic.library import cache_dir
from motionsynth.training.checkpoint import checkpoints
from motionsynth.workflows.reproduce import PRESETS, evaluate_run, reproduce, with_preset
from tests.helpers import free_port, short_clips

PAPER_ROWS = ("real", "real + Attention WGAN-GP", "real + LSTM", "Attention WGAN-GP only", "LSTM only")


@pytest.fixture(scope="module")
def smoke(tmp_path_factory):
    out = tmp_path_factory.mktemp("reproduce")
    return out, reproduce(out, preset="smoke", progress=False)


def test_report_has_every_part(smoke):
    out, results = smoke
    # what reproduce's docstring example shows (the same call; tests/test_docstrings.py runs it with -m slow)
    assert results["classification"]["loso"]["classes"] == ["knock", "lift", "throw", "walk"]
    assert sorted(results["models"]) == ["attention", "lstm", "no-attention"]
    for name in ("report.md", "report.html", "results.json"):
        assert (out / name).stat().st_size > 1000
    md = (out / "report.md").read_text()
    assert "The data are SYNTHETIC" in md
    for protocol in ("LOSO", "Stratified k-fold"):
        for row in PAPER_ROWS:
            assert f"| {protocol} | {row} |" in md, (protocol, row)
    assert "(92 ± 7)" in md  # the paper's number beside ours
    html = (out / "report.html").read_text()
    body = re.sub(r"data:image/png;base64,[A-Za-z0-9+/=]*", "", html.split("<body>")[1])  # "http" may be in base64
    assert html.count("data:image/png;base64,") >= 4 and "http" not in body
    saved = json.loads((out / "results.json").read_text())
    assert saved["classification"]["loso"]["wilcoxon"]["real+lstm@20% vs real@20%"]["n"] == 6  # one per subject
    assert "no-attention" not in {k.split("+")[-1] for k in saved["classification"]["loso"]["sets"] if "@" in k}
    standard = saved["evaluation"]["models"]["attention"]["standard"]
    assert standard["fid"]["n"] == PRESETS["smoke"].repetitions
    assert standard["fid_set_size"] == standard["clips"] // 2  # floor and model FID on sets of the same size
    assert "halves A and B of" in md and "trained only on real windows that set contains" in md
    curves = saved["evaluation"]["models"]["lstm"]["curves"]
    walk, knock = curves["walk"], curves["knock"]
    assert knock["fps"] == 30 and walk["fps"] > 90  # gait cycles are resampled: seconds, not frames
    assert knock["angle_frames"] == 70 and walk["angle_frames"] == 100  # 2.33 s, or as much as there is
    assert knock["seconds"][69] == pytest.approx(70 / 30) and len(walk["mean_angle_generated_deg"]) == 100
    rollouts = saved["evaluation"]["models"]["attention"]["rollouts"]
    assert set(rollouts) == {"10s", "30s"} and all(r["finite"] for r in rollouts.values())
    assert (out / rollouts["30s"]["pose_strip"]).is_file()
    assert set(saved["models"]) == {"attention", "lstm", "no-attention"}


def leaks(out: Path) -> list[str]:
    """Every classifier task's training recordings (real, and those its synthetic windows'
    generator trained on) that are also among its test recordings, read from disk."""
    recordings = load_prepared(out / "data" / "prepared").recordings
    found = []
    for protocol in ("loso", "kfold"):
        with np.load(out / "classify" / f"{protocol}-tasks.npz") as tasks:
            for i in range(int(tasks["count"])):
                name, test = str(tasks[f"name_{i}"]), set(recordings[tasks[f"test_{i}"]].tolist())
                seen = set(recordings[tasks[f"real_{i}"]].tolist()) | set(recordings[tasks[f"seeded_{i}"]].tolist())
                if str(tasks[f"generator_{i}"]):
                    g = load_prepared(out / str(tasks[f"generator_{i}"]) / "prepared")
                    trained = g.origin[g.split == "train"]
                    seen |= set(recordings[trained].tolist())
                    if "@" in name and not set(trained.tolist()) <= set(tasks[f"real_{i}"].tolist()):
                        found.append(f"{name}: its scarcity generator trained on windows the classifier was denied")
                if seen & test:
                    found.append(f"{name}: trained on {len(seen & test)} of its test recordings")
    return found


def test_no_classifier_or_generator_saw_a_test_recording(smoke):
    out, _ = smoke
    with np.load(out / "classify" / "kfold-tasks.npz") as tasks:
        assert int(tasks["count"]) == 3 * 7  # every task was checked
    assert leaks(out) == []
    with np.load(out / "classify" / "loso-tasks.npz") as tasks:  # scarce sets are scarce
        sizes = {str(tasks[f"name_{i}"]): len(tasks[f"real_{i}"]) for i in range(int(tasks["count"]))}
    for name, size in sizes.items():
        if "@" in name:
            fraction = int(name.split("@")[1].split("%")[0]) / 100
            full = sizes[re.sub(r"real(\+[\w-]+)?@\d+%", "real", name)]  # the same fold's 100 % real set
            assert abs(size / full - fraction) < 0.03, (name, size, full)


def test_a_reported_f1_is_what_its_classifier_scores(smoke):
    """Retrain one LOSO scarcity task alone from what is on disk (its real and synthetic
    training windows, its test windows, its seed) and get the F1 the report gives it."""
    import zlib

    from motionsynth.evaluation.classify import (
        ClassifierConfig,
        Pool,
        Task,
        class_indices,
        flat_clips,
        train_sequential,
    )
    from motionsynth.evaluation.protocols import f1_per_class

    out, results = smoke
    data = load_prepared(out / "data" / "prepared")
    block = results["classification"]["loso"]
    with np.load(out / "classify" / "loso-tasks.npz") as tasks:
        i = next(
            i for i in range(int(tasks["count"])) if str(tasks[f"name_{i}"]).startswith("loso/real+attention@10%/")
        )
        name, real, seeded = str(tasks[f"name_{i}"]), tasks[f"real_{i}"], tasks[f"seeded_{i}"]
        test, generator = tasks[f"test_{i}"], str(tasks[f"generator_{i}"])
    assert generator.startswith("generators/loso@10%/attention/") and set(seeded) == set(real)
    with np.load(out / generator / "synthetic.npz") as archive:
        synthetic = archive["clips"]
    classes, y = class_indices(data.labels["action"])
    n, prior = len(data.windows), data.windows.shape[1] - synthetic.shape[1]
    pool = Pool(np.concatenate([flat_clips(data.windows[:, prior:]), flat_clips(synthetic)]), np.tile(y, 2), classes)
    fold = name.split("/")[-1]
    seed = zlib.crc32(f"real+attention@10%/{[f['name'] for f in block['folds']].index(fold)}".encode())
    (predicted,) = train_sequential(pool, [Task(name, np.concatenate([real, seeded + n]), test, seed)],
                                    ClassifierConfig(**block["classifier"]))  # fmt: skip
    entry = block["sets"]["real+attention@10%"]
    reported = entry["per_fold_f1"][entry["folds"].index(fold)]
    np.testing.assert_allclose(f1_per_class(y[test], predicted, len(classes)), reported, atol=0.02)


def test_a_leaking_split_is_found_on_disk(tmp_path, monkeypatch):
    """The check above, against a deliberately broken k-fold (windows, not recordings)."""
    from motionsynth.workflows.reproduce import generators

    def by_window(labels, recordings, k=10, generator_folds=5, seed=0, strict=False):
        folds, held = original(labels, np.arange(len(labels)).astype(str), k, generator_folds, seed, strict)
        return folds, held

    original = generators.kfold
    monkeypatch.setattr(generators, "kfold", by_window)
    monkeypatch.setattr(generators, "check_leakage", lambda *a: None)  # the guard would refuse to go on
    small = with_preset("smoke", ablations=(), scarcity=(), rollout_seconds=(2.0,), repetitions=1)
    monkeypatch.setitem(PRESETS, "smoke", small)
    reproduce(tmp_path / "r", preset="smoke", progress=False)
    found = leaks(tmp_path / "r")
    assert found and all(f.startswith("kfold/") for f in found)


def test_resumes_where_it_stopped(smoke, tmp_path):
    out, results = smoke
    copy = tmp_path / "copy"
    shutil.copytree(out, copy)
    # interrupt: one generator mid-training (last checkpoint gone, not marked done); its synthetic
    # windows and every result made from them are still there, and now stale
    folder = copy / "generators" / "kfold" / "attention" / "fold-1"
    (folder / "done.json").unlink()
    run = next((folder / "runs").iterdir())
    checkpoints(run)[-1].unlink()
    before = {p: json.loads((copy / p).read_text())["made_from"] for p in ("classify/kfold.json", "classify/loso.json")}
    with np.load(folder / "synthetic.npz") as archive:
        made_from = str(archive["made_from"])
    loso_written = (copy / "classify" / "loso.json").stat().st_mtime_ns
    again = reproduce(copy, preset="smoke", progress=False)
    assert (folder / "done.json").is_file() and len(list((folder / "runs").iterdir())) == 1  # resumed, not new
    with np.load(folder / "synthetic.npz") as archive:
        assert str(archive["made_from"]) != made_from  # made again by the resumed generator
    assert json.loads((copy / "classify/kfold.json").read_text())["made_from"] != before["classify/kfold.json"]
    assert (copy / "classify" / "loso.json").stat().st_mtime_ns == loso_written  # untouched: still fresh
    # resuming is exact (random state, sampler, optimiser restored), so the numbers are the same
    assert again["classification"] == json.loads(json.dumps(results["classification"]))
    moved = tmp_path / "moved"
    copy.rename(moved)  # paths are stored relative to the folder: a moved reproduction still reads
    assert reproduce(moved, preset="smoke", progress=False)["classification"] == again["classification"]
    with pytest.raises(ConfigError, match="other settings"):
        reproduce(moved, preset="fast", progress=False)


def test_evaluate_one_run(smoke, tmp_path, capsys):
    out, _ = smoke
    run = next((out / "generators" / "loso" / "attention" / "fold-0" / "runs").iterdir())
    result = evaluate_run(run, repetitions=2, progress=False)
    assert result["standard"]["fid"]["n"] == 2 and "foot_skating_m_per_s" in result["per_action"]["walk"]
    again = evaluate_run(run, repetitions=2, progress=False)  # the same evaluator, cached: the same numbers
    assert again["standard"]["fid"] == result["standard"]["fid"]
    key = result["standard"]["evaluator"]["key"]
    assert again["standard"]["evaluator"]["key"] == key and (cache_dir() / f"recogniser-{key}.pt").is_file()
    assert main(["evaluate", "--run", str(run), "--repetitions", "2", "--step", "2", "--label", "affect",
                 "--out", str(tmp_path / "m.json")]) == 0  # fmt: skip
    saved = json.loads((tmp_path / "m.json").read_text())
    assert saved["run"] == str(run) and saved["step"] == 2 and saved["label"] == "affect"
    assert saved["standard"]["evaluator"]["key"] != result["standard"]["evaluator"]["key"]  # another label
    assert "step 2: FID" in capsys.readouterr().out
    assert main(["evaluate", "--run", str(run), "--step", "3", "--out", str(tmp_path / "s.json")]) == 2
    assert "no checkpoint of iteration 3; it keeps iterations 2, 4" in capsys.readouterr().err
    from motionsynth.data.prepare import save_prepared, subset
    from motionsynth.training.run import prepared_path

    own = load_prepared(prepared_path(run))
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
    assert "--data" in (err := capsys.readouterr().err) and "does not exist" in err
    (tmp_path / "broken.csv").write_text("frame,time_s,a_x,a_y,a_z\n0,0,1,2,nan\n")
    assert main(["reproduce", "--data", str(tmp_path / "broken.csv"), "--out", str(tmp_path / "r")]) == 2
    assert "joint coordinates must be finite numbers" in capsys.readouterr().err  # and no folder (below)
    assert main(["reproduce", "--window-mode", "stretch", "--out", str(tmp_path / "r")]) == 2
    assert "the mode must be one of slide, cycle, normalise" in capsys.readouterr().err
    assert main(["reproduce", "--window", "30", "--seed-frames", "20", "--out", str(tmp_path / "r")]) == 2
    assert "--window 30 with --seed-frames 20" in capsys.readouterr().err
    assert main(["evaluate", "--run", str(tmp_path), "--out", str(tmp_path / "m.json")]) == 2
    assert "not a run folder" in capsys.readouterr().err
    assert not (tmp_path / "m.json").exists() and not (tmp_path / "r").exists()


def test_every_model_takes_the_seed_and_chunk_length_asked_for():
    from motionsynth.training.config import framing
    from motionsynth.workflows.reproduce.presets import models

    for key, (_, config) in models(PRESETS["fast"], "action", framing(60, 15)).items():
        assert (config.model.prior, config.model.future, config.train.rollout_chunks) == (15, 15, 3), key
    default = models(PRESETS["fast"], "action", framing(125, 25))["attention"][1]
    assert default == models(PRESETS["fast"], "action")["attention"][1]  # the paper's 25 + 4 x 25 as before


def test_classifier_chunks_give_every_rank_the_same_work():
    from motionsynth.workflows.reproduce.classifiers import even_chunks

    for count, most, world in [(330, 64, 2), (50, 64, 2), (130, 64, 3), (7, 2, 4), (1, 64, 2), (128, 64, 2)]:
        tasks = list(range(count))
        chunks = even_chunks(tasks, most, world)
        sizes = [len(c) for c in chunks]
        assert [t for c in chunks for t in c] == tasks  # every task once, in order
        assert max(sizes) <= most and max(sizes) - min(sizes) <= 1, (count, sizes)
        assert len(chunks) % world == 0 or len(chunks) == count, (count, sizes)
        shares = [sum(sizes[r::world]) for r in range(world)]
        assert max(shares) - min(shares) <= -(-len(chunks) // world), (count, shares)
    assert [len(c) for c in even_chunks(list(range(330)), 64, 2)] == [55] * 6
    assert even_chunks([], 64, 2) == []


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
    parts = {p.name for p in (tmp_path / "r" / "classify" / "parts").iterdir()}
    assert parts >= {"loso-0.npz", "loso-1.npz", "kfold-0.npz", "kfold-1.npz"}  # both ranks train in each protocol
    spread = json.loads((tmp_path / "r" / "results.json").read_text())
    for folder in ("generators/kfold/lstm/fold-2", "generators/loso@10%/attention/fold-1"):
        with np.load(tmp_path / "r" / folder / "synthetic.npz") as a, np.load(out / folder / "synthetic.npz") as b:
            np.testing.assert_allclose(a["clips"], b["clips"], atol=1e-3)  # each generator trained alike
    for protocol in ("loso", "kfold"):
        ours, alone = spread["classification"][protocol], results["classification"][protocol]
        assert ours["folds"] == alone["folds"] and set(ours["sets"]) == set(alone["sets"])
        for name, entry in alone["sets"].items():  # the same classifiers, whichever rank trained them
            np.testing.assert_allclose(ours["sets"][name]["macro_f1"], entry["macro_f1"], atol=0.05, err_msg=name)


def test_reproduce_on_short_clips_with_ten_made_up_actions(tmp_path):
    """An NPZ as a user would bring one: 6 subjects with ids of their own, 10 action names of
    their own, no affect labels, clips of 1-3 s at 30 fps with dropped frames filled as gaps,
    and a few unusable clips; `reproduce --preset smoke --window-mode normalise` on it."""
    import motionsynth

    actions = [f"gesture-{chr(ord('a') + i)}" for i in range(10)]
    clips = short_clips(actions, subjects=6, repetitions=3, seconds=(1, 3))
    unusable = [clips[0].with_positions(clips[0].positions[:3]), clips[1].with_positions(clips[1].positions, labels={})]
    motionsynth.save(clips + unusable, tmp_path / "mine.npz")
    out = tmp_path / "r"
    assert main(["reproduce", "--preset", "smoke", "--data", str(tmp_path / "mine.npz"), "--window-mode", "normalise",
                 "--out", str(out)]) == 0  # fmt: skip
    results = json.loads((out / "results.json").read_text())
    assert results["data"]["windows"] == len(clips)  # every usable clip is one window
    left = {item["reason"] for item in results["data"]["left_out"]}
    assert len(results["data"]["left_out"]) == 2 and any("too short to time-normalise" in r for r in left)
    assert any("no action label" in r for r in left)
    for protocol in ("loso", "kfold"):
        assert results["classification"][protocol]["classes"] == actions
    md = (out / "report.md").read_text()
    assert "| protocol | training data | " + " | ".join(actions) + " |" in md and "(92 ± 7)" not in md
