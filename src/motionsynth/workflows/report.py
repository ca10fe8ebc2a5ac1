"""The reproduction report: ``report.md``, a self-contained ``report.html`` and ``results.json``.

One list of blocks (headings, paragraphs, tables, images) is rendered twice, as Markdown and
as HTML with the images inlined (base64), so the two say the same thing.
"""

from __future__ import annotations

import base64
import html
import json
from pathlib import Path

import numpy as np

from motionsynth.core.atomic import write_bytes_atomic

# Table I of the paper (F1 %, mean, std over folds).
PAPER_TABLE = {
    ("loso", "real"): ((92, 7), (83, 14), (81, 11), (99, 3)),
    ("loso", "real+attention"): ((92, 8), (85, 9), (79, 15), (99, 3)),
    ("loso", "real+lstm"): ((91, 8), (85, 10), (81, 9), (100, 1)),
    ("loso", "attention only"): ((90, 8), (81, 11), (77, 12), (99, 3)),
    ("loso", "lstm only"): ((81, 11), (73, 8), (50, 15), (97, 5)),
    ("kfold", "real"): ((97, 1), (95, 2), (94, 2), (100, 0)),
    ("kfold", "real+attention"): ((97, 1), (95, 1), (94, 2), (100, 0)),
    ("kfold", "real+lstm"): ((97, 1), (95, 1), (93, 2), (100, 0)),
    ("kfold", "attention only"): ((97, 1), (94, 2), (91, 3), (100, 0)),
    ("kfold", "lstm only"): ((93, 2), (82, 2), (68, 3), (99, 1)),
}
PAPER_CLASSES = ("knock", "lift", "throw", "walk")
PAPER_SCARCITY = {"real+attention@10%": 27, "real+lstm@10%": 23, "real+attention@20%": 9, "real+lstm@20%": 9}
PROTOCOL_NAMES = {"loso": "LOSO", "kfold": "Stratified k-fold"}


def _set_label(name: str, models: dict) -> str:
    """ "real+attention@10%" -> "real + Attention WGAN-GP (10 %)" (see reproduce.set_name)."""
    name, _, fraction = name.partition("@")
    if name.startswith("real+"):
        text = "real + " + models[name.removeprefix("real+")]["name"]
    elif name.endswith(" only"):
        text = models[name.removesuffix(" only")]["name"] + " only"
    else:
        text = name
    return f"{text} ({fraction.replace('%', ' %')})" if fraction else text


def table_one(results: dict) -> tuple[list[str], list[list[str]], list[str]]:
    """Table I rows: ours (paper's) per class; and the cells where they differ by more than
    the paper's own spread (and at least 5 points)."""
    models = results["models"]
    rows, differences = [], []
    for protocol, block in results["classification"].items():
        classes = block["classes"]
        order = ["real"] + [f"real+{k}" for k in models] + [f"{k} only" for k in models]
        for name in order:
            entry = block["sets"][name]
            paper = (
                PAPER_TABLE.get((protocol, name))
                if tuple(classes) == PAPER_CLASSES and results["label"] == "action"
                else None
            )
            cells = []
            for c, cls in enumerate(classes):
                mean, std = entry["summary"]["mean"][c], entry["summary"]["std"][c]
                cell = f"{mean:.0f} ± {std:.0f}"
                if paper:
                    cell += f" ({paper[c][0]} ± {paper[c][1]})"
                    if abs(mean - paper[c][0]) > max(paper[c][1], 5):
                        differences.append(
                            f"{PROTOCOL_NAMES[protocol]}, {_set_label(name, models)}, {cls}: ours {mean:.0f} vs paper {paper[c][0]}"
                        )
                cells.append(cell)
            rows.append([PROTOCOL_NAMES[protocol], _set_label(name, models), *cells])
    header = ["protocol", "training data", *next(iter(results["classification"].values()))["classes"]]
    return header, rows, differences  # fmt: skip


def scarcity_rows(results: dict) -> list[list[str]]:
    block = results["classification"].get("loso")
    if not block:
        return []
    rows = []
    for name, test in block["wilcoxon"].items():
        treated, baseline = name.split(" vs ")
        a, b = block["sets"][baseline]["macro_f1"], block["sets"][treated]["macro_f1"]
        gain = 100 * (np.mean(b) - np.mean(a))
        paper = PAPER_SCARCITY.get(treated)
        rows.append([
            _set_label(treated, results["models"]), _set_label(baseline, results["models"]),
            f"{100 * np.mean(a):.1f}", f"{100 * np.mean(b):.1f}", f"{gain:+.1f}",
            f"{test['p']:.2g}", "" if paper is None else f"+{paper} (P < 0.001)",
        ])  # fmt: skip
    return rows


def standard_rows(results: dict) -> list[list[str]]:
    rows = []
    models = results["evaluation"]["models"]
    first = next(iter(models.values()))["standard"]

    def ci(v):
        return f"{v['mean']:.3f} ± {v['ci95']:.3f}"

    rows.append(["real (floor: disjoint halves of the same size)", ci(first["fid_floor"]), "1",
                 f"{first['evaluator']['accuracy_on_held_out_real']:.3f}", ci(first["diversity_real"]),
                 ci(first["multimodality_real"])])  # fmt: skip
    for key, entry in models.items():
        g = entry["standard"]
        rows.append([results["models"][key]["name"], ci(g["fid"]), f"{g['fid_over_floor']:.1f}", ci(g["accuracy"]),
                     ci(g["diversity"]), ci(g["multimodality"])])  # fmt: skip
    return rows


def motion_rows(results: dict) -> list[list[str]]:
    rows = []
    models = results["evaluation"]["models"]
    names = ["bone_length_error", "foot_skating_m_per_s", "acceleration_m_per_s2", "jerk_m_per_s3", "seam_jump_m"]
    reference = next(iter(models.values()))["real_reference"]
    for action in reference:
        rows.append([f"real ({action})", *[f"{reference[action].get(n, float('nan')):.3g}" for n in names]])
        for key, entry in models.items():
            values = entry["per_action"][action]
            rows.append(
                [f"{results['models'][key]['name']} ({action})", *[f"{values.get(n, float('nan')):.3g}" for n in names]]
            )
    return rows  # fmt: skip


def _figures(out: Path, results: dict) -> dict:
    """Fig. 6 (angle curves), Fig. 7 (per-subject F1 under scarcity); {} without matplotlib."""
    try:
        import matplotlib

        matplotlib.use("Agg")
        import matplotlib.pyplot as plt
    except ImportError:
        return {}
    figures = out / "figures"
    figures.mkdir(exist_ok=True)
    written = {}
    models = results["evaluation"]["models"]
    actions = list(next(iter(models.values()))["curves"])
    fig, axes = plt.subplots(2, len(actions), figsize=(3.2 * len(actions), 6), sharex="col", squeeze=False)
    for column, action in enumerate(actions):
        top, bottom = axes[0, column], axes[1, column]
        curves = next(iter(models.values()))["curves"][action]
        seconds = np.asarray(curves["seconds"][: curves["angle_frames"]])
        top.plot(seconds, curves["mean_angle_truth_deg"], "k-", label="ground truth")
        for key, entry in models.items():
            c = entry["curves"][action]
            top.plot(seconds, c["mean_angle_generated_deg"], label=results["models"][key]["name"])
            bottom.plot(seconds, c["angle_error_deg"], label=results["models"][key]["name"])
        top.set_title(f"{action} ({curves['fps']:.0f} fps)", fontsize=9)
        bottom.set_xlabel("seconds after the seed")
    axes[0, 0].set_ylabel("mean joint angle (deg)")
    axes[1, 0].set_ylabel("mean |angle error| (deg)")
    axes[0, 0].legend(fontsize=7)
    fig.suptitle("Fig. 6: mean angle over the generation horizon, per action")
    fig.tight_layout()
    fig.savefig(figures / "fig6-angles.png", dpi=110)
    plt.close(fig)
    written["fig6"] = "figures/fig6-angles.png"
    block = results["classification"].get("loso")
    scarcity = results["preset"]["scarcity"]
    if block and scarcity:
        fig, axes = plt.subplots(len(scarcity), 1, figsize=(9, 3 * len(scarcity)), squeeze=False)
        for ax, fraction in zip(axes[:, 0], scarcity, strict=True):
            tag = f"@{round(fraction * 100)}%"
            subjects = block["sets"][f"real{tag}"]["folds"]
            x = np.arange(len(subjects))
            names = [f"real{tag}"] + [f"real+{k}{tag}" for k in results["models"] if f"real+{k}{tag}" in block["sets"]]
            width = 0.8 / len(names)
            for i, name in enumerate(names):
                ax.bar(
                    x + i * width,
                    100 * np.array(block["sets"][name]["macro_f1"]),
                    width,
                    label=_set_label(name, results["models"]),
                )
            ax.set_xticks(x + 0.4 - width / 2, subjects, rotation=90, fontsize=7)
            ax.set_ylabel("F1 (%)")
            ax.set_title(f"Fig. 7: per-subject F1, LOSO, {round(fraction * 100)} % of the real training data")
            ax.legend(fontsize=7, loc="lower right")
        fig.tight_layout()
        fig.savefig(figures / "fig7-scarcity.png", dpi=110)
        plt.close(fig)
        written["fig7"] = "figures/fig7-scarcity.png"
    return written  # fmt: skip


def _scarcity_protocol(results: dict) -> str:
    n = len(results["classification"]["loso"]["folds"]) if "loso" in results["classification"] else 0
    if results.get("scarcity_generators", "full") == "subset":
        return (f"Protocol: the generators that augment a scarce training set were trained only on real windows "
                f"that set contains (one per generator fold and fraction), so real + synthetic carries no real "
                f"information the real-only classifier was denied. n = {n} test subjects per test.")  # fmt: skip
    return (f"Protocol: **the first version's shortcut** (--scarcity-generators full): the generators that augment a "
            f"scarce training set were trained on all of the fold's real data, so real + synthetic carries real "
            f"information the real-only classifier was denied; gains are not evidence for synthetic data. "
            f"n = {n} test subjects per test.")  # fmt: skip


def blocks(results: dict, figures: dict) -> list:
    """The report as (kind, ...) items, section by section: to_markdown and to_html render them."""
    sections = (_data_section, _table_section, _scarcity_section, _angle_section, _standard_section,
                _motion_section, _rollout_section, _settings_section)  # fmt: skip
    return [item for section in sections for item in section(results, figures)]


def _data_section(results: dict, figures: dict) -> list:
    data = results["data"]
    b: list = [("h1", 'motionsynth reproduction of "Adversarial Attention for Human Motion Synthesis"')]
    if data["synthetic"]:
        b.append(("p", "**The data are SYNTHETIC**: motionsynth's built-in procedural library, not motion capture. "
                       "Numbers here test the pipeline and the models on data of known structure; they are not the "
                       "paper's experiment, which used the Glasgow Body Movement Library (`--data PATH`)."))  # fmt: skip
    b.append(("p", f"Data: {data['source']}; {data['windows']} windows of {data['window_frames']} frames from "
                   f"{len(data['subjects'])} subjects (at most {data['windows_per_group_cap']} per subject, action "
                   f"and affect). Preset `{results['preset']['name']}`; classified label: {results['label']}."))  # fmt: skip
    return b


def _table_section(results: dict, figures: dict) -> list:
    header, rows, differences = table_one(results)
    b: list = [("h2", "Table I: F1 (%) per class, mean ± std over folds; the paper's numbers in brackets"),
               ("table", header, rows)]  # fmt: skip
    if differences:
        b.append(("p", "Where ours differ from the paper's by more than the paper's own spread (and at least 5 "
                       "points): " + "; ".join(differences) + "."))  # fmt: skip
    else:
        b.append(("p", "No cell differs from the paper's by more than the paper's spread (or 5 points)."))
    return b


def _scarcity_section(results: dict, figures: dict) -> list:
    b: list = [("h2", "Data scarcity (LOSO): mean per-subject macro F1, paired Wilcoxon signed-rank test over test "
                      "subjects"),
               ("p", _scarcity_protocol(results)),
               ("table", ["training set", "against", "baseline F1", "F1", "gain (points)", "P", "paper"],
                scarcity_rows(results))]  # fmt: skip
    if "fig7" in figures:
        b.append(("img", figures["fig7"], "Fig. 7: per-subject F1 under data scarcity"))
    return b


def _angle_section(results: dict, figures: dict) -> list:
    seeds = results["evaluation"]["seed_subjects"]
    b: list = [("h2", "Fig. 6: mean joint angle over the generation horizon"),
               ("p", f"Seeds: every window of the held-out subjects of LOSO generator fold 0 ({', '.join(seeds)}); "
                     "curves per action over the first 2.33 s (the paper's 70 frames at 30 fps; walking's gait "
                     "cycles are resampled to 125 frames, so fewer seconds fit) against the ground-truth "
                     "continuation, in seconds.")]  # fmt: skip
    if "fig6" in figures:
        b.append(("img", figures["fig6"], "Fig. 6: mean angle and angle error"))
    return b


def _standard_section(results: dict, figures: dict) -> list:
    first = next(iter(results["evaluation"]["models"].values()))["standard"]
    return [
        ("h2", "Standard metrics (recognition evaluator trained on real motions; mean ± 1.96 std / sqrt(n))"),
        ("p", f"{first['repetitions']} repetitions over {first['clips']} held-out real clips and their generated "
              f"continuations. FID: the real clips split at random into halves A and B of {first['fid_set_size']} "
              "each; floor = FID(A, B), model = FID(continuations of A's seeds, B), so both have the same sample "
              "size. Diversity from 200 pairs and multimodality from 20 same-class pairs per class, drawn without "
              "replacement. The evaluator is trained once on the real windows outside LOSO generator fold 0 "
              "(cached by data hash); its accuracy on the held-out real clips is "
              f"{first['evaluator']['accuracy_on_held_out_real']:.3f}."),
        ("table", ["", "FID", "FID / floor", "accuracy", "diversity", "multimodality"], standard_rows(results)),
    ]  # fmt: skip


def _motion_section(results: dict, figures: dict) -> list:
    return [
        ("h2", "Motion metrics against the ground-truth continuation (per action)"),
        ("table", ["", "bone-length error", "foot skating (m/s)", "acceleration (m/s²)", "jerk (m/s³)",
                   "seam jump (m)"], motion_rows(results)),
    ]  # fmt: skip


def _rollout_section(results: dict, figures: dict) -> list:
    b: list = [("h2", "Long rollouts: 10 s and 30 s of every action")]
    for key, entry in results["evaluation"]["models"].items():
        name = results["models"][key]["name"]
        for horizon, roll in entry["rollouts"].items():
            errors = ", ".join(f"{a} {100 * v:.0f} %" for a, v in roll["bone_length_error_last_5s"].items())
            b.append(("p", f"{name}, {horizon}: bone-length error in the last 5 s: {errors}; "
                           f"all values finite: {roll['finite']}."))  # fmt: skip
            if roll.get("pose_strip"):
                b.append(("img", roll["pose_strip"], f"{name}, {horizon}"))
    return b


def _settings_section(results: dict, figures: dict) -> list:
    timings = ", ".join(f"{k} {v / 60:.1f} min" for k, v in results["timings_s"].items())
    strict = " (strict: one per test fold)" if results["strict_generator_folds"] else ""
    settings = {"preset": results["preset"], "models": {k: v["config"]["train"] for k, v in results["models"].items()}}
    return [
        ("h2", "Settings, seeds and timing"),
        ("p", f"Timings (this session): {timings}. Generator folds: K = {results['preset']['generator_folds']}"
              f"{strict}; a generator that augments a fold never trained on a recording of its test windows (k-fold "
              "folds hold whole recordings). Classifier seeds are fixed per fold and training set; every setting is "
              "in results.json."),
        ("pre", json.dumps(settings, indent=1)),
    ]  # fmt: skip


def to_markdown(items: list) -> str:
    lines = []
    for item in items:
        kind = item[0]
        if kind == "h1":
            lines += [f"# {item[1]}", ""]
        elif kind == "h2":
            lines += [f"## {item[1]}", ""]
        elif kind == "p":
            lines += [item[1], ""]
        elif kind == "table":
            header, rows = item[1], item[2]
            lines += ["| " + " | ".join(header) + " |", "|" + "---|" * len(header)]
            lines += ["| " + " | ".join(r) + " |" for r in rows] + [""]
        elif kind == "img":
            lines += [f"![{item[2]}]({item[1]})", ""]
        elif kind == "pre":
            lines += ["```", item[1], "```", ""]
    return "\n".join(lines)


def _inline(text: str) -> str:
    parts = html.escape(text).split("**")
    text = "".join(f"<b>{p}</b>" if i % 2 else p for i, p in enumerate(parts))
    parts = text.split("`")
    return "".join(f"<code>{p}</code>" if i % 2 else p for i, p in enumerate(parts))


def to_html(items: list, root: Path) -> str:
    body = []
    for item in items:
        kind = item[0]
        if kind in ("h1", "h2"):
            body.append(f"<{kind}>{html.escape(item[1])}</{kind}>")
        elif kind == "p":
            body.append(f"<p>{_inline(item[1])}</p>")
        elif kind == "table":
            head = "".join(f"<th>{html.escape(h)}</th>" for h in item[1])
            rows = "".join("<tr>" + "".join(f"<td>{html.escape(c)}</td>" for c in r) + "</tr>" for r in item[2])
            body.append(f"<table><tr>{head}</tr>{rows}</table>")
        elif kind == "img":
            data = base64.b64encode((root / item[1]).read_bytes()).decode()
            body.append(
                f'<figure><img alt="{html.escape(item[2])}" src="data:image/png;base64,{data}"><figcaption>{html.escape(item[2])}</figcaption></figure>'
            )
        elif kind == "pre":
            body.append(f"<pre>{html.escape(item[1])}</pre>")
    style = (
        "body{font-family:sans-serif;max-width:1000px;margin:2em auto;padding:0 1em}table{border-collapse:collapse;margin:1em 0}"
        "td,th{border:1px solid #bbb;padding:3px 8px;font-size:90%}img{max-width:100%}pre{background:#f4f4f4;padding:1em;overflow:auto}"
    )
    return f"<!doctype html><html><head><meta charset='utf-8'><title>motionsynth report</title><style>{style}</style></head><body>{''.join(body)}</body></html>\n"  # fmt: skip


def write_report(out: Path, results: dict) -> None:
    figures = _figures(out, results)
    results["figures"] = figures
    items = blocks(results, figures)
    write_bytes_atomic(out / "results.json", json.dumps(results, indent=1, default=_plain).encode())
    write_bytes_atomic(out / "report.md", to_markdown(items).encode())
    write_bytes_atomic(out / "report.html", to_html(items, out).encode())


def _plain(value):
    if isinstance(value, np.integer | np.floating):
        return value.item()
    if isinstance(value, np.ndarray):
        return value.tolist()
    raise TypeError(f"not JSON: {type(value)}")
