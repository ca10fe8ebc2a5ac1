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


def main() -> None:
    parser = argparse.ArgumentParser()
    parser.add_argument("--real", type=Path, default=HERE.parents[1] / "shared" / "data" / "real")
    args = parser.parse_args()
    spec = SyntheticSpec()
    chosen = {}
    for item in recordings(spec, 0):
        if item[3] == "neutral" and item[4] == 1 and item[2] not in chosen:
            chosen[item[2]] = make_recording(spec, *item)
    rows = []
    real = args.real / "bml" / "ale_walk_nu_1_fin.ptd"
    if real.is_file():
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            walk = motionsynth.load(real)
        rows.append(
            (walk.with_positions(walk.positions[300:420]), "REAL: Body Movement Library, ale walk neutral (2 s)")
        )
    synthetic = chosen["walk"]
    rows.append(
        (synthetic.with_positions(synthetic.positions[300:420]), f"SYNTHETIC: {synthetic.subject} walk neutral (2 s)")
    )
    for action in ("knock", "lift", "throw"):
        m = chosen[action]
        rows.append((m, f"SYNTHETIC: {m.subject} {action} neutral ({m.duration:.1f} s)"))
    out = pose_strip(
        [canonicalise(m) for m, _ in rows], HERE / "images" / "library.png", poses=12, titles=[t for _, t in rows]
    )
    print(f"wrote {out}")


if __name__ == "__main__":
    main()
