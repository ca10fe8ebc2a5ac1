"""How well a timeline's takes join and read as their actions.

Per boundary: the largest frame step (joints' mean displacement, averaged over the takes)
within two frames of it, over the larger of the real median frame steps of the two actions it
joins, at the take's rate (a walking step is no jump when a walk ends).

Per segment: the share of takes that a recognition evaluator trained on real windows recognises
as the segment's action, from one second into the segment, at the action's own rate, on a clip
cut as the real windows it learned from were cut: for actions cut into gait cycles (walking),
the first whole gait cycle (heel strike to heel strike, time-normalised to the window, the seed
frames left out, as ``data prepare`` cuts real walks); for the others, the next frames. The
evaluator never saw walking that starts mid-stride: on the quickstart's held-out real walks it
recognises 100 % of cycle-cut clips and 56 % of clips started at a random moment
(``benchmarks/bench_evaluator_phase.py``).
"""

from __future__ import annotations

import numpy as np

from motionsynth.core.errors import DataError
from motionsynth.data.segment import gait_cycles
from motionsynth.evaluation.metrics import frame_steps
from motionsynth.evaluation.recogniser import Evaluator, flat
from motionsynth.generation.timeline import at_times

JUDGED_FROM_S = 1.0  # a segment is judged from one second in: its transition is behind it
SEAM_FRAMES = 2  # the seam's jump: the largest frame step within this many frames of the boundary


def measure_takes(takes: list, real_steps: dict[str, float], evaluator: Evaluator, window: int, prior: int,
                  cycles: tuple[str, ...] = ("walk",)) -> dict:  # fmt: skip
    """``takes``: motions of one timeline (``sample(timeline=...)``); ``real_steps``: each
    action's real median frame step (metres) at its own rate; ``window`` and ``prior``: the
    prepared windows' length and the seed frames the evaluator's clips leave out; ``cycles``:
    the actions cut into gait cycles ("*": all). Returns {"boundaries": [...], "segments":
    [...]} (docs/generation.md)."""
    positions = np.stack([t.positions for t in takes]).astype(np.float64)
    fps, segments = takes[0].fps, takes[0].segments

    def step(segment: dict) -> float:  # the action's real step at the take's rate
        return real_steps[segment["action"]] * segment["fps"] / fps

    steps = np.linalg.norm(np.diff(positions, axis=1), axis=-1).mean(axis=(0, 2))  # (T - 1,) over takes, joints
    boundaries = []
    for before, segment in zip(segments, segments[1:]):
        b = segment["start_frame"]  # the take's frame at the segment's first new frame
        jump = float(steps[max(b - SEAM_FRAMES, 0) : b + SEAM_FRAMES].max())  # the largest step across the seam
        boundaries.append({"from": before["action"], "into": segment["action"], "frame": b,
                           "jump_over_real_step": jump / max(step(before), step(segment)),
                           "jump_over_real_step_of_new_action": jump / step(segment)})  # fmt: skip
    judged = []
    frames = window - prior
    for segment in segments:
        clips = [_clip(take, segment, window, prior, cyclic="*" in cycles or segment["action"] in cycles)
                 for take in takes]  # fmt: skip
        found = np.array([c is not None for c in clips])
        wanted = evaluator.labels([segment["action"]])[0]
        predicted = np.full(len(clips), -1)
        if found.any():
            _, predicted[found] = evaluator.features(flat(np.stack([c for c in clips if c is not None])))
        named = dict(zip(*np.unique(np.asarray(evaluator.classes)[predicted[found]], return_counts=True)))
        judged.append({"action": segment["action"], "recognised": float(np.mean(predicted == wanted)),
                       "recognised_as": {str(k): int(v) for k, v in named.items()},
                       "no_gait_cycle": int((~found).sum()), "seconds_judged": frames / segment["fps"],
                       "seconds_available": segment["end_s"] - segment["start_s"] - JUDGED_FROM_S})  # fmt: skip
    return {"takes": len(takes), "fps": fps, "boundaries": boundaries, "segments": judged}


def _clip(take, segment: dict, window: int, prior: int, cyclic: bool) -> np.ndarray | None:
    """(window - prior, J, 3) frames of ``take`` judged for ``segment`` (see the module's
    docstring); None where a cyclic segment holds no whole gait cycle after its first second."""
    times = np.arange(take.num_frames) / take.fps
    flat_positions = take.positions.reshape(1, take.num_frames, -1).astype(np.float64)
    start = segment["start_s"] + JUDGED_FROM_S
    if not cyclic:
        query = start + np.arange(window - prior) / segment["fps"]
        return at_times(times, flat_positions, query).reshape(window - prior, *take.positions.shape[1:])
    span = np.arange(start, segment["end_s"], 1 / segment["fps"])
    part = take.with_positions(at_times(times, flat_positions, span).reshape(len(span), *take.positions.shape[1:]),
                               fps=segment["fps"], metadata={})  # fmt: skip
    try:
        return gait_cycles(part, frames=window)[0].positions[prior:]
    except (DataError, IndexError):
        return None


def real_steps(data, index: np.ndarray | None = None) -> dict[str, float]:
    """Each action's real median frame step (metres, at its windows' rate) in prepared ``data``."""
    index = np.arange(len(data.windows)) if index is None else index
    actions = data.labels["action"][index]
    return {
        a: float(np.median(frame_steps(data.windows[index[actions == a]].astype(np.float64))))
        for a in sorted(set(actions.tolist()))
    }
