"""Draw the pictures in README.md and docs/ (needs matplotlib, in the dev extra).

python docs/figures.py [--real ../shared/data/real]
"""

from __future__ import annotations

import argparse
import warnings
from pathlib import Path

import motionsynth
from motionsynth.data.preprocess import canonicalise
from motionsynth.data.synthetic.library import SyntheticSpec, make_recording, recordings
from motionsynth.viz.render import pose_strip

HERE = Path(__file__).resolve().parent


WANTED = [  # (action, variant kind) rows of the picture, in order
    ("knock", "knuckles"), ("knock", "low"), ("lift", "squat"), ("lift", "side"),
    ("throw", "overarm"), ("throw", "underarm"), ("throw", "dart"), ("throw", "throw-in"), ("throw", "picked up"),
]  # fmt: skip


def _variants(spec: SyntheticSpec) -> list:
    """The first neutral or happy recording of each wanted variant, searching subject by subject."""
    found: dict = {}
    for s in range(spec.subjects):
        for item in recordings(spec, s):
            if item[2] == "walk" or item[3] not in ("neutral", "happy"):
                continue
            motion = make_recording(spec, *item)
            variant = motion.metadata["variant"]
            key = (item[2], "picked up" if variant.get("pickup") else variant["kind"])
            if key in WANTED and key not in found:
                found[key] = motion
        if len(found) == len(WANTED):
            break
    return [found[k] for k in WANTED if k in found]


def _action_span(motion):
    """The labelled movement of an arm-action recording, 0.3 s either side (idle time cut)."""
    start, end = motion.metadata["variant"]["action_s"]
    a, b = int(max(0.0, start - 0.3) * motion.fps), int(min(motion.duration, end + 0.3) * motion.fps)
    return motion.with_positions(motion.positions[a:b])


def main() -> None:
    parser = argparse.ArgumentParser()
    parser.add_argument("--real", type=Path, default=HERE.parents[1] / "shared" / "data" / "real")
    args = parser.parse_args()
    spec = SyntheticSpec()
    rows = []
    real = args.real / "bml" / "ale_walk_nu_1_fin.ptd"
    if real.is_file():
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            walk = motionsynth.load(real)
        rows.append(
            (walk.with_positions(walk.positions[300:420]), "REAL: Body Movement Library, ale walk neutral (2 s)")
        )
    synthetic = make_recording(spec, *next(i for i in recordings(spec, 0) if i[2] == "walk" and i[3] == "neutral"))
    rows.append(
        (synthetic.with_positions(synthetic.positions[300:420]), f"SYNTHETIC: {synthetic.subject} walk neutral (2 s)")
    )
    for m in _variants(spec):
        v = m.metadata["variant"]
        hand = {"l": "left hand", "r": "right hand", "both": "both hands"}[v["hand"]]
        cut = _action_span(m)
        kind = v["kind"] + (f" after picking the ball up from the {v['pickup']}" if v.get("pickup") else "")
        title = f"SYNTHETIC: {m.subject} {m.labels['action']} {m.labels['affect']}, {kind}, {hand} ({cut.duration:.1f} s of {m.duration:.1f} s)"
        rows.append((cut, title))
    out = pose_strip(
        [canonicalise(m) for m, _ in rows], HERE / "images" / "library.png", poses=12, titles=[t for _, t in rows]
    )
    print(f"wrote {out}")


if __name__ == "__main__":
    main()
