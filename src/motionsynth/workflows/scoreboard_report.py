"""``scoreboard.md``: the comparison's tables, with the targets of the model-quality goals."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from motionsynth.core.atomic import write_bytes_atomic

# (key, label, target test or None); a target returns True when the value meets it
SET_COLUMNS = (
    ("fid_over_floor", "FID / floor", lambda v: v <= 5.0),
    ("cas", "CAS", lambda v: v >= 0.9),
    ("diversity_over_real", "diversity / real", lambda v: abs(v - 1) <= 0.15),
    ("multimodality_over_real", "multimodality / real", lambda v: abs(v - 1) <= 0.25),
    ("recognition_accuracy", "recognition acc.", None),
)
ROLLOUT_COLUMNS = (
    ("bone_error_1_5s", "bone err 1-5 s", lambda v: v < 0.005, "{:.2%}"),
    ("bone_error_25_30s", "bone err 25-30 s", lambda v: v < 0.005, "{:.2%}"),
    ("acceleration_25_30s_over_real", "accel / real", lambda v: 0.67 <= v <= 1.5, "{:.2f}"),
    ("energy_25_30s_over_real", "energy 25-30 s / real", lambda v: 0.67 <= v <= 1.5, "{:.2f}"),
    ("foot_skating_over_real", "skating / real", lambda v: v <= 1.5, "{:.2f}"),
    ("npss_0_5s", "NPSS 0-5 s", None, "{:.3f}"),
    ("npss_25_30s", "NPSS 25-30 s", None, "{:.3f}"),
    ("npss_late_over_early", "NPSS late / early", lambda v: v <= 1.5, "{:.2f}"),
    ("seam_jump_over_real_step", "seam / real step", None, "{:.2f}"),
    ("chunk_locked_over_real", "chunk-locked / real", None, "{:.2f}"),
    ("bend_share_20_30s", "bends 20-30 s", None, "{:.2f}"),
    ("lean_share_20_30s", "leans 20-30 s", None, "{:.2f}"),
)


def _set_values(scores: dict) -> dict:
    """The short-horizon columns' values of one model's scores."""
    s = scores["short_horizon"]
    return {
        "fid_over_floor": s["fid_over_floor"],
        "cas": scores["classification_accuracy_score"]["score"],
        "diversity_over_real": s["diversity_over_real"],
        "multimodality_over_real": s["multimodality_over_real"],
        "recognition_accuracy": s["recognition_accuracy"],
    }


def goals_missed(scores: dict) -> list[str]:
    """The model-quality targets one model's scores miss, as their column labels ("CAS",
    "lift: skating / real")."""
    values = _set_values(scores)
    missed = [label for k, label, test in SET_COLUMNS if test is not None and not test(values[k])]
    for action, r in scores["rollouts"].items():
        missed += [
            f"{action}: {label}"
            for k, label, test, _ in ROLLOUT_COLUMNS
            if test and r[k] is not None and not test(r[k])
        ]
    return missed


def over_seeds(models: dict, groups: dict[str, list[str]]) -> dict:
    """Per model trained once per seed (``groups``: model -> the names of its runs, one per
    seed), the mean, least and largest value over the seeds of each short-horizon measure and
    of CAS per action, and the goals each seed's run misses."""

    def spread(values: list[float]) -> dict:
        return {"mean": float(np.mean(values)), "min": float(min(values)), "max": float(max(values)),
                "values": [float(v) for v in values]}  # fmt: skip

    out = {}
    for model, names in groups.items():
        runs = [models[n] for n in names]
        values = [_set_values(r) for r in runs]
        summary = {k: spread([v[k] for v in values]) for k, _, _ in SET_COLUMNS}
        actions = runs[0]["classification_accuracy_score"]["per_action"]
        summary["cas_per_action"] = {
            a: spread([r["classification_accuracy_score"]["per_action"][a] for r in runs]) for a in actions
        }
        missed = [goals_missed(r) for r in runs]
        summary["goals_missed"] = {"per_run": missed, "counts": [len(m) for m in missed],
                                   "total": sum(len(m) for m in missed)}  # fmt: skip
        out[model] = {"runs": names, **summary}
    return out


def _confusion_lines(models: dict) -> list[str]:
    """Where CAS is lost: each model's held-out real clips of every action as its
    generated-trained classifiers take them (scoreboards written before it lack the table)."""
    measured = {n: s["classification_accuracy_score"]["confusion"] for n, s in models.items()
                if "confusion" in s["classification_accuracy_score"]}  # fmt: skip
    if not measured:
        return []
    classes = list(next(iter(measured.values())))
    lines = ["", "Held-out real clips as the classifiers trained on generated clips only take them (share of "
             "each action's clips, mean over the CAS classifiers)", "",
             "| model | real action | " + " | ".join(f"taken for {c}" for c in classes) + " |",
             "|" + "---|" * (2 + len(classes))]  # fmt: skip
    for name, confusion in measured.items():
        for c in classes:
            lines.append(f"| {name} | {c} | " + " | ".join(f"{confusion[c][d]:.2f}" for d in classes) + " |")
    return lines


def _seed_lines(board: dict) -> list[str]:
    """The table of ``board["seeds"]``: each model's measures over its training seeds."""
    seeds = board["seeds"]
    actions = list(next(iter(seeds["models"].values()))["cas_per_action"])
    lines = [f"## Over training seeds {', '.join(str(s) for s in seeds['seeds'])}: mean (least - largest)", "",
             "One run per model and seed, all measured as above (the rows of each run are in the tables above and "
             "below; the pictures show each model's first seed).", "",
             "| model | " + " | ".join(label for _, label, _ in SET_COLUMNS) + " | CAS per action ("
             + " / ".join(actions) + ") | goals missed per seed (total) |", "|" + "---|" * (3 + len(SET_COLUMNS))]  # fmt: skip
    for model, s in seeds["models"].items():
        cells = [f"{s[k]['mean']:.2f} ({s[k]['min']:.2f} - {s[k]['max']:.2f})" for k, _, _ in SET_COLUMNS]
        per_action = " / ".join(f"{s['cas_per_action'][a]['mean']:.2f}" for a in actions)
        missed = s["goals_missed"]
        counts = ", ".join(str(c) for c in missed["counts"])
        lines.append(f"| {model} | " + " | ".join(cells) + f" | {per_action} | {counts} ({missed['total']}) |")
    return [*lines, ""]


def _mark(test, value) -> str:
    if test is None or value is None:
        return ""
    return " ✓" if test(value) else " ✗"


def _number(value) -> str:
    return "-" if value is None else f"{value:.3f}"


def _set_row(name: str, scores: dict) -> list[str]:
    s = scores["short_horizon"]
    values = _set_values(scores)
    cells = [f"{values[k]:.2f}{_mark(test, values[k])}" for k, _, test in SET_COLUMNS]
    fid = f"{s['fid']['mean']:.2f} ± {s['fid']['ci95']:.2f} (floor {s['fid_floor']['mean']:.2f})"
    return [name, f"{scores['iterations']} it / {scores['training_seconds']:.0f} s", fid, *cells]


def _rollout_cell(r: dict, key: str, test, fmt: str) -> str:
    """One rollout measure with its target's mark, and the bootstrap interval where it has one
    (``<key>_90``); "-" for None or a measure an older version did not record."""
    if r.get(key) is None:
        return "-"
    interval = r.get(f"{key}_90")
    spread = "" if interval is None else " ({})".format("-".join(fmt.format(v) for v in interval))
    return fmt.format(r[key]) + _mark(test, r[key]) + spread


def write_markdown(path: Path, board: dict) -> Path:
    models = board["models"]
    lines = [
        f"# Scoreboard ({board['preset']['name']} preset)",
        "",
        f"Data: {board['data']['source']}"
        + (" (SYNTHETIC, not motion capture)" if board["data"]["synthetic"] else "")
        + f"; {board['data']['train_windows']} training and {board['data']['test_windows']} held-out windows; "
        f"held-out subjects {', '.join(board['data']['test_subjects'])}.",
        "",
        f"Recognition evaluator: accuracy {board['evaluator']['accuracy_on_held_out_real']:.3f} on held-out real clips "
        f"(trained once on the real training split; cache key {board['evaluator']['cache_key']}).",
        "",
        f"Statistics: {board['statistics']}.",
        "",
        "✓ / ✗: the model-quality targets (FID <= 5x floor, CAS >= 0.9, diversity within 15 %, multimodality within 25 %; "
        "bone error < 0.5 %, acceleration and energy at 25-30 s within [0.67, 1.5] x real, foot skating <= 1.5x real, "
        "NPSS at 25-30 s <= 1.5x its 0-5 s value).",
        "",
        "## Short horizon (100 generated frames from every held-out seed)",
        "",
        "| model | budget used | FID | " + " | ".join(label for _, label, _ in SET_COLUMNS) + " |",
        "|" + "---|" * (3 + len(SET_COLUMNS)),
    ]
    lines += ["| " + " | ".join(_set_row(name, s)) + " |" for name, s in models.items()]
    actions = list(next(iter(models.values()))["rollouts"])
    lines += ["", "Per action: FID / floor, and CAS (generated-only recall / real-trained recall)", "",
              "| model | " + " | ".join(actions) + " |", "|" + "---|" * (1 + len(actions))]  # fmt: skip
    for name, s in models.items():
        per_fid = s["short_horizon"]["per_action"]
        per_cas = s["classification_accuracy_score"]["per_action"]
        cells = [
            f"{per_fid[a]['fid_over_floor']:.1f} / {per_cas[a]:.2f}" if a in per_fid else f"- / {per_cas[a]:.2f}"
            for a in actions
        ]
        lines.append(f"| {name} | " + " | ".join(cells) + " |")
    lines += _confusion_lines(models)
    if board.get("seeds"):
        lines += ["", *_seed_lines(board)]
    seconds = board["preset"]["rollout_seconds"]
    lines += ["", f"## {seconds:g} s rollouts ({board['preset']['rollout_samples']} per action, held-out seeds)", ""]
    for action in actions:
        lines += [f"### {action}", "", "| model | " + " | ".join(label for _, label, _, _ in ROLLOUT_COLUMNS) + " | frozen | exploding |",
                  "|" + "---|" * (3 + len(ROLLOUT_COLUMNS))]  # fmt: skip
        for name, s in models.items():
            r = s["rollouts"][action]
            cells = [_rollout_cell(r, k, test, fmt) for k, _, test, fmt in ROLLOUT_COLUMNS]
            lines.append(f"| {name} | " + " | ".join(cells) + f" | {r['frozen']} | {r['exploding']} |")
        real = board["real"][action]
        lines += ["", f"Real {action}: acceleration {real['acceleration_m_per_s2']:.2f} m/s², energy "
                  f"{real['energy_m_per_s']:.3f} m/s, foot-skating ratio {real['foot_skating_ratio']:.3f}, NPSS real vs real "
                  f"{real['npss_real_vs_real']:.3f}, chunk-locked share {_number(real['chunk_locked_share'])}, share that bends {_number(real.get('bend_share'))} and leans {_number(real.get('lean_share'))}, {real['clips']} clips at {real['fps_median']:.0f} fps.", ""]  # fmt: skip
        if action in board.get("pictures", {}):
            lines += [f"![{action}]({board['pictures'][action]})", ""]
    write_bytes_atomic(path, "\n".join(lines).encode())
    return path
