"""Draw the pictures in README.md and docs/ (needs matplotlib, in the dev extra).

python docs/figures.py [--real ../shared/data/real]
"""

from __future__ import annotations

import argparse
import warnings
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

import motionsynth  # noqa: E402
from motionsynth.data.preprocess import canonicalise  # noqa: E402
from motionsynth.data.synthetic.library import SyntheticSpec, make_recording, recordings  # noqa: E402

HERE = Path(__file__).resolve().parent


def pose_strip(ax, motion, seconds, title, step=0.55):
    """Side view (X forward, Z up) of poses at regular times, shifted along X."""
    canonical = canonicalise(motion).positions
    for k, t in enumerate(np.linspace(0, motion.duration - 1 / motion.fps, seconds)):
        pose = canonical[int(t * motion.fps)]
        for a, b in motion.skeleton.bones:
            left = "left" in motion.skeleton.joint_names[b]
            ax.plot(
                [pose[a, 0] + k * step, pose[b, 0] + k * step],
                [pose[a, 2], pose[b, 2]],
                color="tab:blue" if left else "tab:red",
                lw=1.6,
            )
    ax.set_title(title, fontsize=9, loc="left")
    ax.set_aspect("equal")
    ax.axis("off")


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
    figure, axes = plt.subplots(len(rows), 1, figsize=(10, 1.9 * len(rows)))
    for ax, (motion, title) in zip(axes, rows):
        pose_strip(ax, motion, 12, title)
    figure.tight_layout()
    out = HERE / "images" / "library.png"
    figure.savefig(out, dpi=110)
    print(f"wrote {out}")


if __name__ == "__main__":
    main()
