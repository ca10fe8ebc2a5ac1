import csv
import json
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

import motionsynth
from motionsynth import LabelError
from motionsynth.data.prepare import PrepareOptions, prepare, save_prepared
from motionsynth.generation import Synthesizer
from motionsynth.training.config import Config
from motionsynth.training.run import train
from tests.helpers import in_process, recording

REPO = Path(__file__).resolve().parents[1]


@pytest.fixture(scope="module")
def runs(tmp_path_factory):
    root = tmp_path_factory.mktemp("gen")
    motions = [
        recording(a, f, s) for s in range(3) for a in ("walk", "knock", "lift", "throw") for f in ("neutral", "sad")
    ]
    data = save_prepared(
        prepare(motions, PrepareOptions(test_subjects=(motions[-1].subject,)), progress=False), root / "prepared"
    )
    attention = train(Config.from_toml("smoke", ["model.residual=true"]), data, root / "runs", progress=False)
    lstm = train(
        Config.from_toml("smoke", ["model.kind='lstm'", "train.lr=0.001", "name='lstm'"]),
        data,
        root / "runs",
        progress=False,
    )
    return {"attention": attention, "lstm": lstm}


def cli(*args):
    env = dict(os.environ, PYTHONPATH=str(REPO / "src"))
    return subprocess.run(
        [sys.executable, "-m", "motionsynth", *args], capture_output=True, text=True, env=env, timeout=300
    )


@pytest.mark.parametrize("model", ["attention", "lstm"])
def test_thirty_seconds_of_every_action(runs, model):
    synthesizer = Synthesizer.from_run(runs[model])
    for action in ("walk", "knock", "lift", "throw"):
        motions = synthesizer.sample(action=action, seconds=30, count=2, seed=1)
        assert len(motions) == 2 and all(m.labels == {"action": action} for m in motions)
        assert abs(motions[0].duration - 30) < 0.05 and np.isfinite(motions[0].positions).all()
        assert motions[0].metadata["model"] == model and motions[0].metadata["run"] == str(runs[model])
        assert motions[0].metadata["step"] == 4 and motions[0].metadata["seed"] == 1


def test_keep_bones_holds_the_seed_bone_lengths(runs):
    from motionsynth.core.skeleton import bone_lengths

    synthesizer = Synthesizer.from_run(runs["attention"])
    raw, kept = (synthesizer.sample(action="lift", seconds=10, count=3, seed=2, keep_bones=k) for k in (False, True))
    bones = synthesizer.skeleton.bones
    for r, k in zip(raw, kept, strict=True):
        seed_lengths = bone_lengths(k.positions[:25].astype(np.float64), bones).mean(axis=0)
        np.testing.assert_array_equal(r.positions[:25], k.positions[:25])  # the seed is the seed
        error = np.abs(bone_lengths(k.positions[25:].astype(np.float64), bones) / seed_lengths - 1)
        assert error.max() < 1e-4, error.max()  # float32 round trip through the normaliser
        assert np.abs(bone_lengths(r.positions[25:].astype(np.float64), bones) / seed_lengths - 1).max() > 1e-2
        assert k.metadata["keep_bones"] and not r.metadata["keep_bones"]


def test_same_seed_same_motion_and_labels_are_checked(runs):
    synthesizer = Synthesizer.from_run(runs["attention"])
    a = synthesizer.sample(action="knock", seconds=3, count=2, seed=5)
    b = synthesizer.sample(action="knock", seconds=3, count=2, seed=5)
    np.testing.assert_array_equal(a[1].positions, b[1].positions)
    with pytest.raises(LabelError, match="valid actions: knock, lift, throw, walk"):
        synthesizer.sample(action="jump")
    with pytest.raises(LabelError, match="not conditioned on affect"):
        synthesizer.sample(action="walk", affect="sad")


def test_generate_cli_writes_motions_and_diagnostics(runs, tmp_path):
    out, diagnostics = tmp_path / "walk.npz", tmp_path / "walk.json"
    result = cli(
        "generate",
        "--run",
        str(runs["attention"]),
        "--action",
        "walk",
        "--seconds",
        "10",
        "--count",
        "3",
        "--out",
        str(out),
        "--diagnostics",
        str(diagnostics),
    )
    assert result.returncode == 0, result.stderr
    motions = motionsynth.load_many(out)
    assert len(motions) == 3 and motions[0].labels == {"action": "walk"} and motions[0].source == "generated"
    rows = json.loads(diagnostics.read_text())["motions"][0]
    assert len(rows) == 10 and {"bone_length_error", "motion_energy_m_per_s", "lowest_ankle_m", "finite"} <= set(
        rows[0]
    )
    result = cli(
        "generate",
        "--run",
        str(runs["attention"]),
        "--action",
        "lift",
        "--seed-from-data",
        "test",
        "--seconds",
        "4",
        "--out",
        str(tmp_path / "t.npz"),
    )
    assert result.returncode == 0, result.stderr


def test_generate_bad_input(runs, tmp_path):
    run = str(runs["attention"])
    broken = tmp_path / "broken"
    (broken / "checkpoints").mkdir(parents=True)
    (broken / "config.json").write_text("{}")
    (broken / "checkpoints" / "checkpoint-1.pt").write_bytes(b"not a checkpoint")
    cases = [
        (["--run", run, "--action", "jump"], "unknown action 'jump'; valid actions: knock, lift, throw, walk"),
        (["--run", str(tmp_path / "missing"), "--action", "walk"], "is not a run folder"),
        (["--run", str(broken), "--action", "walk"], "not a readable checkpoint"),
        (["--run", run, "--action", "walk", "--seconds", "-3"], "--seconds must give more than the 25 seed frames"),
        (["--run", run, "--action", "walk", "--seconds", "1e9"], "at most a million frames"),
    ]
    for number, (args, message) in enumerate(cases):  # the first through a real interpreter, the rest in this one
        result = (cli if number == 0 else in_process)("generate", *args, "--out", str(tmp_path / "x.npz"))
        assert result.returncode == 2 and message in result.stderr and "Traceback" not in result.stderr, (
            args,
            result.stderr,
        )
    result = in_process("generate", "--run", run, "--action", "walk", "--out", str(tmp_path / "no" / "x.npz"))
    assert result.returncode == 2 and "does not exist" in result.stderr
    assert not (tmp_path / "x.npz").exists()


def test_a_timeline_is_one_continuous_take(runs, tmp_path, capsys):
    from motionsynth.cli.main import main

    synthesizer = Synthesizer.from_run(runs["attention"])
    rates = {
        a: synthesizer.default_seeds({"action": a}, 1, np.random.default_rng(0))[1] for a in ("walk", "knock", "throw")
    }
    takes = synthesizer.sample(timeline="walk:2,knock:1.5,throw:2", count=2, seed=3)
    fps = max(rates.values())  # the take is written at the highest of its actions' training rates
    frames = int(round(5.5 * fps))
    assert takes[0].fps == fps and rates["walk"] > 2 * rates["knock"]  # gait cycles are time-normalised
    assert len(takes) == 2 and all(t.num_frames == frames and np.isfinite(t.positions).all() for t in takes)
    segments = takes[0].metadata["timeline"]
    assert [s["action"] for s in segments] == ["walk", "knock", "throw"] and takes[0].labels == {
        "timeline": "walk:2,knock:1.5,throw:2"
    }
    assert segments[0]["start_frame"] == 0 and segments[-1]["end_frame"] == frames
    for before, after in zip(segments, segments[1:]):
        assert before["end_frame"] == after["start_frame"]
        # each segment runs at its action's own rate and starts with the first call after the one before it
        assert after["fps"] == rates[after["action"]]
        assert 0 <= after["start_s"] - (2.0 if after["action"] == "knock" else 3.5) <= 25 / before["fps"] + 1 / fps
    # the control really changes: the same seeds rolled out as walking all along differ after the first boundary
    walking = synthesizer.sample(timeline="walk:5.5", count=2, seed=3)
    plain = synthesizer.sample(action="walk", seconds=5.5, count=2, seed=3)  # one segment is a plain rollout
    np.testing.assert_allclose(walking[0].positions, plain[0].positions, atol=1e-5)
    # (the take's frames within one knock frame of the boundary are interpolated towards the knock)
    cut = segments[1]["start_frame"] - int(np.ceil(fps / rates["knock"]))
    np.testing.assert_array_equal(walking[0].positions[:cut], takes[0].positions[:cut])
    assert not np.allclose(walking[0].positions[cut:], takes[0].positions[cut:])
    blended = synthesizer.sample(timeline="walk:2,knock:1.5,throw:2", count=2, seed=3, blend_chunks=1)
    assert blended[0].metadata["blend_chunks"] == 1 and not np.allclose(blended[0].positions, takes[0].positions)
    assert main(["generate", "--run", str(runs["attention"]), "--timeline", "walk:2,lift:2", "--count", "2",
                 "--out", str(tmp_path / "t.npz")]) == 0  # fmt: skip
    assert "lift: 2.1" in capsys.readouterr().out  # the first call after 2 s of walking
    back = motionsynth.load_many(tmp_path / "t.npz")
    assert [s["action"] for s in back[0].metadata["timeline"]] == ["walk", "lift"]
    # export, render and view show the segments
    assert main(["export", str(tmp_path / "t.npz"), "--format", "csv", "--out", str(tmp_path / "csv")]) == 0
    assert "the segments of 2 timeline take(s)" in capsys.readouterr().out
    with open(tmp_path / "csv" / "t-000-walk_2_lift_2.segments.csv") as stream:
        rows = list(csv.DictReader(stream))
    boundary = back[0].metadata["timeline"][1]["start_frame"]
    assert [(r["label"], int(r["start_frame"])) for r in rows] == [("walk", 0), ("lift", boundary)]
    with open(tmp_path / "csv" / "t-000-walk_2_lift_2.csv") as stream:
        numbers = [int(r["segment"]) for r in csv.DictReader(stream)]
    assert numbers == [0] * boundary + [1] * (back[0].num_frames - boundary)
    again = motionsynth.load(tmp_path / "csv" / "t-000-walk_2_lift_2.csv")  # the segment column is passed over
    np.testing.assert_allclose(again.positions, back[0].positions, atol=1e-6)
    from motionsynth.viz.viewer import viewer_page

    assert '"segments":[{"label":"walk","start_s":0.0,' in viewer_page(back[:1])


def test_timeline_mistakes_are_one_clear_error(runs, tmp_path, capsys):
    from motionsynth.cli.main import main

    synthesizer = Synthesizer.from_run(runs["attention"])
    with pytest.raises(LabelError, match="unknown action 'dance'; valid actions: knock, lift, throw, walk"):
        synthesizer.sample(timeline="walk:2,dance:2")
    with pytest.raises(LabelError, match="this run is not conditioned on affect"):
        synthesizer.sample(timeline="walk@sad:2,knock:2")
    with pytest.raises(LabelError, match="timeline item 'knock': expected action:seconds"):
        synthesizer.sample(timeline="walk:2,knock")
    with pytest.raises(LabelError, match="shorter than one generator call"):
        synthesizer.sample(timeline="walk:2.013,knock:0.001,lift:2")
    run = str(runs["attention"])
    assert (
        main(["generate", "--run", run, "--timeline", "walk:2", "--action", "walk", "--out", str(tmp_path / "x.npz")])
        == 2
    )
    assert "leave out --action and --affect" in capsys.readouterr().err and not (tmp_path / "x.npz").exists()


def test_many_motions_are_written_in_shards_and_a_rerun_continues(runs, tmp_path, capsys):
    from motionsynth.cli.main import main

    args = ["generate", "--run", str(runs["attention"]), "--action", "knock", "--seconds", "2", "--count", "5",
            "--shard-size", "2"]  # fmt: skip
    assert main([*args, "--out", str(tmp_path / "x.npz")]) == 2
    assert "give a folder as --out" in capsys.readouterr().err and not (tmp_path / "x.npz").exists()
    out = tmp_path / "many"
    assert main([*args, "--out", str(out)]) == 0
    printed = capsys.readouterr().out
    assert "5 motions in 3 shards of up to 2" in printed and "shard 3/3: 1 motions" in printed
    first = motionsynth.load_many(out)
    assert len(first) == 5 and sorted(p.name for p in out.glob("part-*.npz")) == [f"part-0000{i}.npz" for i in range(3)]
    assert not np.allclose(first[0].positions, first[2].positions)  # each shard draws with its own seed
    batches = Synthesizer.from_run(runs["attention"]).sample_batches(5, 2, action="knock", seconds=2, skip={0, 2})
    ((k, motions),) = list(batches)  # the Python API makes the same batches
    assert k == 1 and all(np.array_equal(a.positions, b.positions) for a, b in zip(motions, first[2:4], strict=True))
    (out / "part-00001.npz").unlink()  # as if interrupted while writing shard 2: only complete shards remain
    assert main([*args, "--out", str(out)]) == 0
    assert "1 shards already there" not in (printed := capsys.readouterr().out) and "2 shards already there" in printed
    again = motionsynth.load_many(out)
    for a, b in zip(first, again, strict=True):
        np.testing.assert_array_equal(a.positions, b.positions)  # the continued run made the same shard
    assert main([*args[:-1], "3", "--out", str(out)]) == 2  # other settings are refused
    assert "made with other settings" in capsys.readouterr().err


def test_an_affect_conditioned_run_seeds_from_the_affect_asked_for(runs, tmp_path):
    from motionsynth.training.run import prepared_path

    run = train(Config.from_toml("smoke", ["data.control=['action', 'affect']", "train.iterations=2"]),
                prepared_path(runs["attention"]), tmp_path, progress=False)  # fmt: skip
    synthesizer = Synthesizer.from_run(run)
    bank = synthesizer.payload["seeds"]["combined"]
    assert set(bank) == {f"{a}|{f}" for a in ("knock", "lift", "throw", "walk") for f in ("neutral", "sad")}
    assert {x["affect"] for x in bank["walk|sad"]["labels"]} == {"sad"}
    seeds, _ = synthesizer.default_seeds({"action": "walk", "affect": "sad"}, 6, np.random.default_rng(0))
    stored = bank["walk|sad"]["prior"].numpy()
    assert all(any(np.array_equal(s, t) for t in stored) for s in seeds)  # only sad walks seed a sad walk
    sad = synthesizer.sample(action="walk", affect="sad", seconds=2, count=2)
    assert sad[0].labels == {"action": "walk", "affect": "sad"}


def test_seed_motions_temperature_and_weights(runs, tmp_path):
    walk = recording("walk", "neutral", 2)
    synthesizer = Synthesizer.from_run(runs["attention"])
    from_motion = synthesizer.sample(action="walk", seconds=2, count=2, seeds=walk, seed=4)
    seeds, fps = synthesizer.seeds_from(walk, {"action": "walk"}, 2)  # what generate --seed-motion uses
    same = synthesizer.sample(action="walk", seconds=2, count=2, seeds=seeds, fps=fps, seed=4)
    np.testing.assert_array_equal(from_motion[0].positions, same[0].positions)
    still = [synthesizer.sample(action="walk", seconds=2, count=1, seeds=seeds[:1], fps=fps, seed=s, temperature=0.0)
             for s in (1, 2)]  # fmt: skip
    np.testing.assert_array_equal(still[0][0].positions, still[1][0].positions)  # no noise: one motion
    noisy = [synthesizer.sample(action="walk", seconds=2, count=1, seeds=seeds[:1], fps=fps, seed=s) for s in (1, 2)]
    assert not np.allclose(noisy[0][0].positions, noisy[1][0].positions)
    with pytest.raises(LabelError, match="temperature must be 0 or more"):
        synthesizer.sample(action="walk", temperature=-1)
    averaged = train(Config.from_toml("smoke", ["train.ema=0.5"]), training_data(runs), tmp_path, progress=False)
    a, r = Synthesizer.from_run(averaged), Synthesizer.from_run(averaged, weights="raw")
    assert (a.weights, r.weights, synthesizer.weights) == ("average", "raw", "raw")  # smoke keeps no average
    key = next(k for k in a.generator.state_dict() if k.endswith("weight"))
    assert not np.allclose(a.generator.state_dict()[key], r.generator.state_dict()[key])
    assert a.sample(action="walk", seconds=2)[0].metadata["weights"] == "average"


def training_data(runs):
    from motionsynth.training.run import prepared_path

    return prepared_path(runs["attention"])


def test_a_reseed_transition_eases_into_a_seed_of_the_new_action_with_exact_bones(runs):
    from motionsynth.core.skeleton import BML15, bone_lengths
    from motionsynth.data.preprocess import canonicalise, resample
    from motionsynth.generation.timeline import transition_frames
    from tests.helpers import recording

    walk = canonicalise(resample(recording("walk", "neutral", 0), 30.0)).positions[None, :25]
    knock = canonicalise(resample(recording("knock", "neutral", 1), 30.0)).positions[None, 40:65]
    frames = transition_frames(walk, knock, BML15)
    lengths = bone_lengths(walk.astype(np.float64), BML15.bones).mean(axis=1)
    np.testing.assert_allclose(bone_lengths(frames, BML15.bones), np.repeat(lengths[:, None], 25, 1), atol=1e-5)
    first_step = np.linalg.norm(frames[0, 0] - walk[0, -1], axis=-1).mean()
    walking_step = np.median(np.linalg.norm(np.diff(walk[0], axis=0), axis=-1).mean(axis=-1))
    assert first_step < walking_step  # eases out of the last pose (within a real frame step: bones made exact)
    from motionsynth.core.skeleton import set_bone_lengths

    np.testing.assert_allclose(frames[0, -1], set_bone_lengths(knock[0, -1], BML15, lengths[0]), atol=1e-5)  # ...in
    synthesizer = Synthesizer.from_run(runs["attention"])
    reseeded = synthesizer.sample(timeline="walk:2,knock:2", count=2, seed=3)
    control = synthesizer.sample(timeline="walk:2,knock:2", count=2, seed=3, transition="control")
    segment = reseeded[0].metadata["timeline"][1]
    cut = segment["start_frame"] - int(np.ceil(reseeded[0].fps / segment["fps"]))
    np.testing.assert_array_equal(reseeded[0].positions[:cut], control[0].positions[:cut])
    assert not np.allclose(reseeded[0].positions[cut:], control[0].positions[cut:])
    assert reseeded[0].metadata["transition"] == "reseed" and control[0].metadata["transition"] == "control"
    with pytest.raises(LabelError, match="transition must be one of reseed, control"):
        synthesizer.sample(timeline="walk:2,knock:2", transition="cut")
