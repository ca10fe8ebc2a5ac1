import os
import warnings

import numpy as np
import pytest
from joblib import Parallel, delayed
from sklearn.linear_model import LogisticRegression
from sklearn.pipeline import make_pipeline
from sklearn.preprocessing import StandardScaler

import motionsynth
from motionsynth import BML15, ConfigError
from motionsynth.data.gait import measure_gait
from motionsynth.data.library import read_library
from motionsynth.data.prepare import PrepareOptions, segment_all
from motionsynth.data.synthetic import (
    SyntheticSpec,
    actions,
    load_synthetic,
    parse_spec,
    variants,
    write_synthetic_tree,
)
from motionsynth.data.synthetic.actions import AFFECTS, walk
from motionsynth.data.synthetic.body import (
    _REAL_IDS,
    KNOCK_WAYS,
    LIFT_FROM,
    LIFTS,
    THROWS,
    body_positions,
    make_subjects,
    place_in_world,
)
from motionsynth.data.synthetic.calibration import calibration_table
from motionsynth.formats.ptd import format_ptd
from tests.helpers import SMALL, recording


@pytest.fixture(scope="session")
def library():
    """The default library (30 subjects x 4 actions x 4 affects), cached between runs."""
    return load_synthetic(SyntheticSpec(), progress=False)


@pytest.fixture(scope="session")
def pieces(library):
    return segment_all(library, PrepareOptions(), progress=False)[0]


def test_deterministic_for_a_seed():
    a = recording("throw", "angry", 1)
    b = motionsynth.data.synthetic.library.make_recording(SMALL, 1, make_subjects(4, 0)[1], "throw", "angry", 1)
    np.testing.assert_array_equal(a.positions, b.positions)
    other = SyntheticSpec(subjects=4, repetitions=2, walks=1, walk_seconds=12.0, seed=1)
    assert make_subjects(4, 1)[0].id != make_subjects(4, 0)[0].id or not np.allclose(
        recording("walk", spec=other).positions[:50], recording("walk").positions[:50]
    )


def test_subjects_are_adults_with_unique_invented_ids():
    subjects = make_subjects(30, 0)
    ids = [s.id for s in subjects]
    assert len(set(ids)) == 30 and all(len(i) == 3 and i.isalpha() for i in ids) and not set(ids) & _REAL_IDS
    statures = np.array([s.stature for s in subjects])
    assert 1.5 < statures.min() and statures.max() < 1.95 and statures.std() > 0.04
    assert {s.handedness for s in subjects} <= {"l", "r"}


@pytest.mark.parametrize("difficulty", ["hard", "easy"])
@pytest.mark.parametrize("action", ["walk", "knock", "lift", "throw"])
def test_bones_are_exactly_constant_before_noise_and_differ_between_subjects(action, difficulty):
    rng = np.random.default_rng(0)
    thighs = []
    for subject in make_subjects(3, 0, difficulty):
        if action == "walk":
            pose, heading = walk(subject, AFFECTS["happy"], rng, 10.0, 60.0)
        elif difficulty == "hard":
            pose, heading, _ = variants.arm_action(action, subject, AFFECTS["angry"], rng, 60.0)
        else:
            pose, heading = actions.arm_action(action, subject, AFFECTS["angry"], rng, 60.0)
        p = place_in_world(subject, body_positions(subject, pose), heading, np.zeros(2))
        lengths = np.stack([np.linalg.norm(p[:, a] - p[:, b], axis=-1) for a, b in BML15.bones], axis=1)
        assert (lengths.max(0) - lengths.min(0)).max() < 1e-3  # < 1 mm within the subject
        thighs.append(lengths[0, BML15.bones.index((BML15.index("left_hip"), BML15.index("left_knee")))])
    assert np.ptp(thighs) > 0.005


def test_realism_details():
    m = recording("knock", "neutral", 2)
    assert m.source == "synthetic" and m.metadata["synthetic"] and m.fps == 60.0
    drift = lambda a, b: np.linalg.norm(m.positions[b] - m.positions[a], axis=-1).max()  # noqa: E731
    assert drift(0, 15) < 0.02 and drift(-16, -1) < 0.02  # starts and ends at rest (at least 0.3 s)
    wrist = "right_wrist" if m.metadata["variant"]["hand"] == "r" else "left_wrist"
    assert np.ptp(m.positions[:, BML15.index(wrist), 2]) > 0.4  # the knocking arm rises
    walks = [recording("walk", f, s) for s in range(4) for f in AFFECTS]
    gaps = [w.gaps for w in walks if w.gaps is not None]
    assert gaps, "some recordings have dropped markers"
    text = format_ptd(next(w for w in walks if w.gaps is not None)).decode()
    assert " 0 0 0 " in text or text.split("\n")[1].startswith("0 0 0")  # written as the library does
    # marker noise of a few millimetres on otherwise rigid bones
    jitter = np.std(np.diff(m.positions[:60, BML15.index("head")], n=2, axis=0))
    assert 0.0005 < jitter < 0.006


def test_walking_speed_ranks_sad_neutral_happy_angry(library):
    speeds = {}
    for m in library:
        if m.labels["action"] == "walk":
            speeds.setdefault(m.labels["affect"], []).append(measure_gait(m)["walking speed (m/s)"])
    median = {a: np.median(v) for a, v in speeds.items()}
    assert median["sad"] < median["neutral"] < min(median["happy"], median["angry"]), median


# measured 2026-12-18 on the default library (docs/synthetic.md): action 0.831, affect 0.483 (the
# library before throws that start with a pick-up: 0.845 and 0.475; the first, easy library: 0.9999
# and 0.752, outside the band; the library before its long tail of ways: 0.949 and 0.494, outside
# the action band too)
BAND = {"action": (0.80, 0.87), "affect": (0.42, 0.58)}


def window_features(p):
    x = p.positions.reshape(len(p.positions), -1).astype(np.float64)
    return np.concatenate([x.mean(0), x.std(0), np.abs(np.diff(x, axis=0)).mean(0) * p.fps, [p.duration]])


def leave_one_subject_out(features, labels, subjects):
    """Logistic regression's predictions for each subject's windows, trained on the other
    subjects'. Each fold starts from the previous fold's weights (warm start): the problem is
    convex, so it reaches the same optimum as from zero (to the solver's tolerance) in a third
    (action) to two thirds (affect) of the iterations."""
    classifier = LogisticRegression(max_iter=2000, C=0.1, warm_start=True)
    predicted = np.empty_like(labels)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        for subject in np.unique(subjects):
            test = subjects == subject
            scaler = StandardScaler().fit(features[~test])
            classifier.fit(scaler.transform(features[~test]), labels[~test])
            predicted[test] = classifier.predict(scaler.transform(features[test]))
    return predicted


def test_recognition_proxy_lands_in_its_measured_band(pieces):
    """A cheap proxy of ``data calibrate --recognition`` (docs/synthetic.md): logistic regression
    on per-window summary features, leave-one-subject-out, on every third window of the default
    library. Its action accuracy sits in a band below the first (easy) library's 99.99 %, as the
    CNN's per-class F1 sits near the paper's; affect stays well above chance and far from perfect;
    identity stays recoverable, as in real marker data."""
    pieces = pieces[::3]
    features = np.stack([window_features(p) for p in pieces])
    subjects = np.array([p.subject for p in pieces])
    names = ("action", "affect")
    labels = {name: np.array([p.labels[name] for p in pieces]) for name in names}
    predicted = Parallel(n_jobs=2)(delayed(leave_one_subject_out)(features, labels[n], subjects) for n in names)
    accuracy = {name: float((p == labels[name]).mean()) for name, p in zip(names, predicted)}
    walking = labels["action"] == "walk"
    repetition = np.array([p.metadata["repetition"] for p in pieces])
    train, test = walking & (repetition == 1), walking & (repetition == 2)
    classifier = make_pipeline(StandardScaler(), LogisticRegression(max_iter=2000, C=0.1))
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        classifier.fit(features[train], subjects[train])
    accuracy["identity"] = float((classifier.predict(features[test]) == subjects[test]).mean())
    print("synthetic library, logistic regression:", accuracy)
    assert BAND["action"][0] <= accuracy["action"] <= BAND["action"][1], accuracy
    assert BAND["affect"][0] <= accuracy["affect"] <= BAND["affect"][1], accuracy
    assert accuracy["identity"] >= 5 / 30


def test_every_action_is_done_in_several_ways(library):
    """The default library's variants (docs/synthetic.md): who does what, and how."""
    ways: dict = {}
    for m in library:
        if m.labels["action"] != "walk":
            v = m.metadata["variant"]
            ways.setdefault(m.labels["action"], []).append((v["kind"], v["hand"]))
    kinds = {a: {k for k, _ in w} for a, w in ways.items()}
    assert kinds["throw"] == set(THROWS) and kinds["lift"] == set(LIFTS) and kinds["knock"] == set(KNOCK_WAYS)
    arm = [m.metadata["variant"] for m in library if m.labels["action"] != "walk"]
    assert {v["source"] for v in arm if "source" in v} == set(LIFT_FROM)  # floor, chair, table
    assert {v["bursts"] for v in arm if "bursts" in v} == {1, 2, 3}
    assert 0.05 < np.mean([v["overhead"] for v in arm if "overhead" in v]) < 0.5  # some loads go overhead
    lifts = [h for _, h in ways["lift"]]
    assert 0.3 < lifts.count("both") / len(lifts) < 0.9  # one hand or both
    dominant = {m.subject: m.metadata["handedness"] for m in library}
    knocks = [(m.subject, m.metadata["variant"]["hand"]) for m in library if m.labels["action"] == "knock"]
    off_hand = np.mean([hand != dominant[s] for s, hand in knocks])
    assert 0.2 < off_hand < 0.5  # either hand knocks, the dominant one more often
    assert 0.02 < np.mean([h == "l" for h in dominant.values()]) < 0.3  # some left-handers
    intensity = [m.metadata["variant"]["affect_intensity"] for m in library if m.labels["affect"] != "neutral"]
    assert np.percentile(intensity, 10) < 0.4 and np.percentile(intensity, 90) > 0.9  # affect overlaps


def test_easy_library_is_the_first_library():
    """difficulty=easy regenerates the first library: one way per action, no idling."""
    spec = SyntheticSpec(subjects=2, repetitions=1, walks=1, walk_seconds=8.0, difficulty="easy")
    motion = next(
        m for m in load_synthetic(spec, cache=False, progress=False, workers=1) if m.labels["action"] == "lift"
    )
    assert motion.metadata["difficulty"] == "easy" and "variant" not in motion.metadata
    subject = make_subjects(2, 0, "easy")[0]
    assert subject.fidget == 0.0 and subject.habits == {} and subject.expressiveness == 1.0
    assert make_subjects(2, 0, "hard")[0].id == subject.id  # the same people, with more style


def test_calibration_against_the_real_walk(real_ptd):
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        real = motionsynth.load(real_ptd)
    rows = calibration_table([real], SyntheticSpec(actions=("walk",), affects=("neutral",)), progress=False)
    outside = [(r["measure"], r["real"], r["synthetic_min"], r["synthetic_max"]) for r in rows if not r["contained"]]
    assert not outside
    assert len(rows) == 14


def test_ptd_tree_reads_back_identically(tmp_path):
    spec = SyntheticSpec(subjects=2, repetitions=1, walks=1, walk_seconds=8.0)
    count = write_synthetic_tree(spec, tmp_path / "lib", progress=False, workers=1)
    assert count == 2 * 4 * 4 and (tmp_path / "lib" / "synthetic.json").is_file()
    back = read_library(tmp_path / "lib", progress=False)
    assert not back.skipped and len(back.motions) == count
    memory = {
        (m.subject, m.labels["action"], m.labels["affect"]): m
        for m in load_synthetic(spec, cache=False, progress=False, workers=1)
    }
    for m in back.motions:
        original = memory[(m.subject, m.labels["action"], m.labels["affect"])]
        assert m.metadata["synthetic"] and m.labels == original.labels
        np.testing.assert_array_equal(m.positions, original.positions)
        assert format_ptd(m) == format_ptd(original)
        np.testing.assert_array_equal(
            m.gaps if m.gaps is not None else 0, original.gaps if original.gaps is not None else 0
        )


def test_spec_spelling_and_errors(tmp_path, monkeypatch):
    assert parse_spec("subjects=3,seed=2,actions=walk+knock") == SyntheticSpec(
        subjects=3, seed=2, actions=("walk", "knock")
    )
    with pytest.raises(ConfigError, match="valid keys: subjects, seed"):
        parse_spec("subject=3")
    with pytest.raises(ConfigError, match="unknown synthetic action jump"):
        parse_spec("actions=jump")
    with pytest.raises(ConfigError, match="must be a number"):
        parse_spec("seed=x")
    assert parse_spec("difficulty=easy").difficulty == "easy" and SyntheticSpec().difficulty == "hard"
    with pytest.raises(ConfigError, match="unknown synthetic difficulty 'medium'; valid: hard, easy"):
        parse_spec("difficulty=medium")
    monkeypatch.setenv("MOTIONSYNTH_CACHE", str(tmp_path))
    first = motionsynth.load_many("synthetic:subjects=1,repetitions=1,walks=1,walk_seconds=6")
    assert len(list(tmp_path.glob("synthetic-*.npz"))) == 1
    again = motionsynth.load_many("synthetic:subjects=1,repetitions=1,walks=1,walk_seconds=6")
    np.testing.assert_array_equal(first[3].positions, again[3].positions)


def test_a_script_without_a_main_guard_can_build_the_library(tmp_path):
    """A plain script (no ``if __name__ == "__main__":``) that builds an uncached library: the
    worker processes must not re-run it (spawn would, and fail)."""
    import subprocess
    import sys
    from pathlib import Path

    script = tmp_path / "plain.py"
    script.write_text('import motionsynth\nprint(len(motionsynth.load_many("synthetic:subjects=2,seed=321")))\n')
    env = {**os.environ, "MOTIONSYNTH_CACHE": str(tmp_path / "cache"),
           "PYTHONPATH": str(Path(__file__).resolve().parents[1] / "src")}  # fmt: skip
    result = subprocess.run([sys.executable, str(script)], capture_output=True, text=True, env=env, timeout=300)
    assert result.returncode == 0, result.stderr[-2000:]
    assert result.stdout.strip() == "256"
