"""How hard a library is to recognise: the paper's CNN under leave-one-subject-out (LOSO).

``motionsynth data calibrate --recognition [SPEC]`` cuts a library into windows as
``reproduce --preset fast`` does (at most 10 windows per subject, action and affect; the
classifiers see the 100 frames after each window's 25-frame seed) and trains the fast preset's
CNN once per held-out subject on 100 %, 20 % and 10 % of the other subjects' windows (the
paper's scarcity fractions, section IV-B), for the action label, and once at 100 % for the
affect label. It reports per-class F1 (percent, mean and standard deviation over the held-out
subjects) beside the paper's real-only LOSO row of Table I, and the affect accuracy.
"""

from __future__ import annotations

import sys
import time
import zlib
from dataclasses import asdict

import numpy as np

from motionsynth.core.errors import DataError
from motionsynth.data.prepare import PrepareOptions, cap_per_group, prepare
from motionsynth.data.splits import leave_one_subject_out
from motionsynth.evaluation.classify import ClassifierConfig, Pool, Task, class_indices, flat_clips, train_batched
from motionsynth.evaluation.protocols import f1_per_class, scarce
from motionsynth.models.config import ModelConfig

# Table I of the paper, LOSO, real-only row: mean and standard deviation over subjects.
PAPER_REAL_LOSO = {"knock": 92.0, "lift": 83.0, "throw": 81.0, "walk": 99.0}
PAPER_REAL_LOSO_STD = {"knock": 7.0, "lift": 14.0, "throw": 11.0, "walk": 3.0}
FRACTIONS = (1.0, 0.2, 0.1)
# What the default built-in library should measure (docs/synthetic.md, "How hard it is").
TARGETS = {"per_class_within": 8.0, "macro_at_10_max": 75.0, "affect_accuracy": (35.0, 60.0)}


def recognition_difficulty(
    motions: list, source: str = "", *, classifier: ClassifierConfig | None = None, progress: bool = True
) -> dict:
    """LOSO recognition of ``motions`` (see the module docstring); a JSON-ready dict."""
    from motionsynth.workflows.reproduce import PRESETS

    fast = PRESETS["fast"]
    config = classifier or fast.classifier
    prior = ModelConfig().prior  # the generators' seed frames; classifiers see the rest of each window
    started = time.time()

    def say(text: str) -> None:  # stderr: stdout may be the JSON
        if progress:
            print(text, file=sys.stderr)

    say(f"[1/3] windows ({source or 'motions'})")
    data = prepare(motions, PrepareOptions(), source=source, progress=progress)
    keep = cap_per_group(data, fast.windows_per_group)
    subjects = data.subjects[keep]
    if len(set(subjects.tolist())) < 3:
        raise DataError(f"{source or 'the data'}: LOSO recognition needs at least 3 subjects")
    clips = flat_clips(data.windows[keep][:, prior:])
    actions, y_action = class_indices(data.labels["action"][keep])
    affects, y_affect = class_indices(data.labels["affect"][keep])
    folds = leave_one_subject_out(subjects)
    n = len(keep)
    action_tasks, affect_tasks, meta = [], [], []
    for index, (train_all, test) in enumerate(folds):
        name = str(subjects[test[0]])
        for fraction in FRACTIONS:
            train = scarce(train_all, y_action, fraction, seed=1000 * index + round(fraction * 100))
            seed = zlib.crc32(f"{fraction}/{index}".encode())
            action_tasks.append(Task(f"action@{fraction}/{name}", train, test, seed))
            meta.append((fraction, test))
        affect_tasks.append(Task(f"affect/{name}", train_all, test, zlib.crc32(f"affect/{index}".encode())))
    if len(affects) < 2:
        affect_tasks = []
    say(f"[2/3] {len(action_tasks) + len(affect_tasks)} classifiers ({len(folds)} held-out subjects x "
        f"{len(FRACTIONS)} fractions" + (" + affect" if affect_tasks else "") + f"), {config.steps} steps each, batched",
    )  # fmt: skip
    predictions = train_batched(Pool(clips, y_action, actions), action_tasks, config, progress, "action classifiers")
    affect_predictions = train_batched(
        Pool(clips, y_affect, affects), affect_tasks, config, progress, "affect classifiers"
    )
    say("[3/3] scores")
    per_class: dict[float, list] = {f: [] for f in FRACTIONS}
    affect_accuracy = []
    for (fraction, test), predicted in zip(meta, predictions, strict=True):
        per_class[fraction].append(f1_per_class(y_action[test], predicted, len(actions)) * 100)
    for task, predicted in zip(affect_tasks, affect_predictions, strict=True):
        affect_accuracy.append(float(np.mean(predicted == y_affect[task.test])) * 100)
    result = {
        "source": source,
        "windows": int(n),
        "subjects": len(folds),
        "classes": actions,
        "affects": affects,
        "classifier": asdict(config),
        "loso": {},
        "loso_std": {},
        "macro_f1": {},
        "macro_f1_std": {},
        "affect_accuracy": float(np.mean(affect_accuracy)) if affect_accuracy else None,
        "affect_accuracy_std": float(np.std(affect_accuracy, ddof=1)) if len(affect_accuracy) > 1 else None,
        "affect_chance": 100.0 / len(affects),
        "paper_real_loso": PAPER_REAL_LOSO,
        "paper_real_loso_std": PAPER_REAL_LOSO_STD,
    }
    for fraction, rows in per_class.items():
        a = np.asarray(rows)
        key = str(fraction)
        result["loso"][key] = {c: float(v) for c, v in zip(actions, a.mean(axis=0))}
        result["loso_std"][key] = {c: float(v) for c, v in zip(actions, a.std(axis=0, ddof=1))}
        result["macro_f1"][key] = float(a.mean(axis=1).mean())
        result["macro_f1_std"][key] = float(a.mean(axis=1).std(ddof=1))
    result["targets"] = check_targets(result)
    result["seconds"] = round(time.time() - started, 1)
    return result


def check_targets(result: dict) -> dict:
    """Which of the default library's difficulty targets ``result`` meets."""
    full = result["loso"]["1.0"]
    gaps = {c: full[c] - PAPER_REAL_LOSO[c] for c in full if c in PAPER_REAL_LOSO}
    low, high = TARGETS["affect_accuracy"]
    affect = result["affect_accuracy"]
    return {
        "per_class_gap": gaps,
        "per_class_within_8": bool(gaps) and all(abs(g) <= TARGETS["per_class_within"] for g in gaps.values()),
        "macro_at_10_at_most_75": result["macro_f1"]["0.1"] <= TARGETS["macro_at_10_max"],
        "affect_in_35_60": affect is not None and low <= affect <= high,
    }


def format_difficulty(result: dict) -> str:
    """The result as a table: per-class F1 at each fraction beside the paper's real-only row."""
    classes = result["classes"]
    lines = [f"{result['source']}: {result['windows']} windows, {result['subjects']} held-out subjects (LOSO)"]
    lines.append(f"{'training data':14s} " + " ".join(f"{c:>13s}" for c in classes) + f" {'macro':>13s}")
    for key, row in result["loso"].items():
        std = result["loso_std"][key]
        cells = " ".join(f"{row[c]:6.1f} ± {std[c]:4.1f}" for c in classes)
        lines.append(
            f"{f'{float(key):.0%}':14s} {cells} {result['macro_f1'][key]:6.1f} ± {result['macro_f1_std'][key]:4.1f}"
        )
    paper = " ".join(
        f"{result['paper_real_loso'][c]:6.1f} ± {result['paper_real_loso_std'][c]:4.1f}"
        if c in PAPER_REAL_LOSO
        else f"{'':13s}"
        for c in classes
    )
    lines.append(f"{'paper, 100%':14s} {paper}")
    if result["affect_accuracy"] is not None:
        lines.append(
            f"affect accuracy (LOSO, 100%): {result['affect_accuracy']:.1f} ± {result['affect_accuracy_std']:.1f} % "
            f"(chance {result['affect_chance']:.0f} %)"
        )
    t = result["targets"]
    marks = {True: "met", False: "not met"}
    lines.append(
        f"targets for the default library: per-class F1 within 8 of the paper {marks[t['per_class_within_8']]}; "
        f"macro F1 at 10% <= 75 {marks[t['macro_at_10_at_most_75']]}; affect 35-60 % {marks[t['affect_in_35_60']]}"
    )
    lines.append(f"({result['seconds']:.0f} s)")
    return "\n".join(lines)
