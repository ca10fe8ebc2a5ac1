"""How well a timeline's segments join and read as their actions (not a test: a measurement).

    python benchmarks/bench_timeline.py RUN PREPARED [--timeline walk:5,knock:5,lift:5,throw:5]
        [--samples 16] [--blend-chunks 0] [--transition reseed|control] [--picture strip.png]

RUN: a trained run (e.g. a quickstart's or compare's improved model); PREPARED: the prepared
data it trained on (its held-out split states the evaluator's accuracy). Prints what
``motionsynth.evaluation.timeline.measure_takes`` measures: per boundary, the joint jump across
it over the real median frame step of the actions it joins, at the take's rate (goal <= 2), and
per segment the share of samples the recognition evaluator (trained on real windows, cached)
recognises as that segment's action, from 100 frames at the action's own rate starting one
second into the segment (goal >= 0.8).
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

from motionsynth.data.prepare import load_prepared
from motionsynth.data.synthetic.library import cache_dir
from motionsynth.evaluation.recogniser import evaluator_of
from motionsynth.evaluation.timeline import measure_takes, real_steps
from motionsynth.generation import Synthesizer
from motionsynth.workflows.compare import presets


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
    print("recognition evaluator (trained once on the real training windows, cached) ...", flush=True)
    evaluator = evaluator_of(data, train, test, "action", prior, presets()["quick"].classifier, cache_dir())
    takes = synthesizer.sample(timeline=args.timeline, count=args.samples, seed=11, blend_chunks=args.blend_chunks,
                               transition=args.transition)  # fmt: skip
    out = {"timeline": args.timeline, "transition": args.transition, "samples": args.samples,
           "evaluator_accuracy": evaluator.accuracy,
           **measure_takes(takes, real_steps(data), evaluator, data.windows.shape[1], prior,
                           tuple(data.manifest["options"]["cycle_actions"]))}  # fmt: skip
    print(json.dumps(out, indent=1))
    if args.picture:
        from motionsynth.viz.render import pose_strip

        pose_strip([takes[0]], args.picture, poses=16, titles=[args.timeline])
        print(f"pose strip: {args.picture}")


if __name__ == "__main__":
    main()
