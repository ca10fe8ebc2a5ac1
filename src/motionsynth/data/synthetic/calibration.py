"""Calibration: the same gait measurements on real walking and on synthetic neutral walks."""

from __future__ import annotations

import numpy as np

from motionsynth.core.motion import Motion
from motionsynth.data.gait import MEASURES, bone_lengths, measure_gait
from motionsynth.data.synthetic.library import SyntheticSpec, generate


def measure(motion: Motion) -> dict[str, float]:
    """Bone lengths (m) and gait measures of one walking motion, one flat dict."""
    return {**{f"{name} (m)": value for name, value in bone_lengths(motion).items()}, **measure_gait(motion)}


def calibration_table(real: list[Motion], spec: SyntheticSpec | None = None, progress: bool = True) -> list[dict]:
    """One row per measure: each real motion's value beside the synthetic neutral walks' range.

    ``contained`` is True when every real value lies within [min, max] of the synthetic ones.
    """
    spec = spec or SyntheticSpec(actions=("walk",), affects=("neutral",))
    synthetic = [
        measure(m) for m in generate(spec, progress) if m.labels["action"] == "walk" and m.labels["affect"] == "neutral"
    ]
    real_values = [measure(m) for m in real]
    rows = []
    for name in synthetic[0]:
        values = np.array([s[name] for s in synthetic])
        reals = [r[name] for r in real_values]
        low, high = float(values.min()), float(values.max())
        rows.append({
            "measure": name,
            "real": reals,
            "synthetic_min": low,
            "synthetic_median": float(np.median(values)),
            "synthetic_max": high,
            "contained": all(low <= r <= high for r in reals),
        })  # fmt: skip
    return rows


def format_table(rows: list[dict]) -> str:
    lines = [f"{'measure':34s} {'real':>16s}   {'synthetic neutral walks: min / median / max':>44s}  ok"]
    for row in rows:
        real = ", ".join(f"{v:.3f}" for v in row["real"])
        synth = f"{row['synthetic_min']:.3f} / {row['synthetic_median']:.3f} / {row['synthetic_max']:.3f}"
        lines.append(f"{row['measure']:34s} {real:>16s}   {synth:>44s}  {'yes' if row['contained'] else 'NO'}")
    return "\n".join(lines)


__all__ = ["MEASURES", "calibration_table", "format_table", "measure"]
