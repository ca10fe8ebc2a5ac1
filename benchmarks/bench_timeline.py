"""How well a timeline's segments join and read as their actions (not a test: a measurement).

    python benchmarks/bench_timeline.py RUN PREPARED [--timeline walk:5,knock:5,lift:5,throw:5]
        [--samples 16] [--blend-chunks 0] [--picture strip.png]

RUN: a trained run (e.g. a quickstart's or compare's improved model); PREPARED: the prepared
data it trained on (its held-out split states the evaluator's accuracy). Prints, per boundary,
the joint jump across it over the real median frame step of the new action at the take's rate
(goal <= 2), and per segment the share of samples the recognition evaluator (trained on real
windows, cached) recognises as that segment's action, from 100 frames at the action's own rate
starting one second into the segment (goal >= 0.8).
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

import numpy as np

from motionsynth.data.prepare import load_prepared
from motionsynth.data.synthetic.library import cache_dir
from motionsynth.evaluation.metrics import frame_steps
from motionsynth.evaluation.recogniser import evaluator_for, flat
from motionsynth.generation import Synthesizer
from motionsynth.workflows.compare import presets


def resample(positions: np.ndarray, fps: float, start_s: float, rate: float, frames: int) -> np.ndarray:
    """(N, T, J, 3) at ``fps`` -> (N, frames, J, 3) at ``rate`` from ``start_s`` (linear)."""
    t = np.arange(positions.shape[1]) / fps
    query = np.clip(start_s + np.arange(frames) / rate, 0, t[-1])
    flat_p = positions.reshape(len(positions), len(t), -1)
    out = np.stack([[np.interp(query, t, flat_p[n, :, c]) for c in range(flat_p.shape[2])] for n in range(len(flat_p))])
    return out.transpose(0, 2, 1).reshape(len(positions), frames, *positions.shape[2:])


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("run", type=Path)
    parser.add_argument("prepared", type=Path)
    parser.add_argument("--timeline", default="walk:5,knock:5,lift:5,throw:5")
    parser.add_argument("--samples", type=int, default=16)
    parser.add_argument("--blend-chunks", type=int, default=0)
    parser.add_argument("--transition", choices=("reseed", "control"), default="reseed")
    parser.add_argument("--picture", type=Path, help="write a pose strip of the first sample")
    args = parser.parse_args()
    synthesizer = Synthesizer.from_run(args.run)
    data = load_prepared(args.prepared)
    prior = synthesizer.config.model.prior
    train, test = data.select("train"), data.select("test")
    clips = flat(data.windows[:, prior:])
    labels = data.labels["action"]
    print("recognition evaluator (trained once on the real training windows, cached) ...", flush=True)
    evaluator = evaluator_for(clips[train], labels[train], clips[test], labels[test], presets()["quick"].classifier,
                              cache_dir())  # fmt: skip
    takes = synthesizer.sample(timeline=args.timeline, count=args.samples, seed=11, blend_chunks=args.blend_chunks,
                               transition=args.transition)  # fmt: skip
    positions = np.stack([t.positions for t in takes]).astype(np.float64)
    fps = takes[0].fps
    segments = takes[0].metadata["timeline"]
    out: dict = {"timeline": args.timeline, "transition": args.transition, "samples": args.samples, "fps": fps, "evaluator_accuracy": evaluator.accuracy,
                 "boundaries": [], "segments": []}  # fmt: skip

    def real_step(segment: dict) -> float:  # real median frame step of the segment's action, at the take's rate
        real = data.windows[labels == segment["action"]].astype(np.float64)
        return float(np.median(frame_steps(real))) * segment["fps"] / fps

    for before, segment in zip(segments, segments[1:]):
        b = segment["start_frame"]
        jump = float(np.linalg.norm(positions[:, b] - positions[:, b - 1], axis=-1).mean())
        reference = max(real_step(before), real_step(segment))  # leaving a walk, a walking step is no jump
        around = float(np.median(frame_steps(positions[:, b - 10 : b + 10])))
        out["boundaries"].append({"from": before["action"], "into": segment["action"], "frame": b,
                                  "jump_over_real_step": jump / reference,
                                  "jump_over_real_step_of_new_action": jump / real_step(segment),
                                  "jump_over_own_step_nearby": jump / around})  # fmt: skip
    for segment in segments:
        clip = resample(positions, fps, segment["start_s"] + 1.0, segment["fps"], clips.shape[1])
        _, predicted = evaluator.features(flat(clip.astype(np.float32)))
        wanted = evaluator.labels([segment["action"]] * len(clip))
        room = segment["end_s"] - segment["start_s"] - 1.0
        named = dict(zip(*np.unique(np.asarray(evaluator.classes)[predicted], return_counts=True)))
        out["segments"].append({"action": segment["action"], "recognised": float(np.mean(predicted == wanted)),
                                "recognised_as": {str(k): int(v) for k, v in named.items()},
                                "seconds_judged": clips.shape[1] / segment["fps"], "seconds_available": room})  # fmt: skip
    print(json.dumps(out, indent=1))
    if args.picture:
        from motionsynth.viz.render import pose_strip

        pose_strip([takes[0]], args.picture, poses=16, titles=[args.timeline])
        print(f"pose strip: {args.picture}")


if __name__ == "__main__":
    main()
