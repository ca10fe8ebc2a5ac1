"""``motionsynth generate``: roll a trained generator out for any length."""

from __future__ import annotations

import argparse
import json
from pathlib import Path

from motionsynth.core.errors import MotionsynthError


def register(commands: argparse._SubParsersAction) -> None:
    parser = commands.add_parser(
        "generate",
        help="generate motions of any length from a trained run",
        description="Autoregressively roll out a run's generator (Attention WGAN-GP or LSTM) from seeds: by default training "
        "seeds stored in its checkpoint, or a seed motion file, or windows of the run's prepared data. Writes NPZ "
        "readable with motionsynth.load_many, labels included.",
    )
    parser.add_argument("--run", type=Path, required=True, help="a run folder (motionsynth train / quickstart)")
    parser.add_argument("--action", help="action to generate (one of the run's)")
    parser.add_argument("--affect", help="affect, for runs conditioned on it")
    parser.add_argument("--seconds", type=float, default=10.0, help="length including the seed frames (default 10)")
    parser.add_argument(
        "--timeline",
        metavar="ACTION[@AFFECT]:SECONDS,...",
        help="one continuous take through several actions (and affects), e.g. 'walk:4,knock:3,walk@sad:5'; "
        "replaces --action, --affect and --seconds; segment boundaries and labels go to each motion's metadata",
    )
    parser.add_argument(
        "--blend-chunks", type=int, default=0, metavar="N",
        help="with --timeline: blend the control over N generator calls after each boundary (default 0: switch)",
    )  # fmt: skip
    parser.add_argument("--count", type=int, default=1, help="number of motions (default 1)")
    parser.add_argument("--seed", type=int, default=0, help="random seed for seeds and noise (default 0)")
    source = parser.add_mutually_exclusive_group()
    source.add_argument("--seed-motion", type=Path, help="a motion file whose first frames seed every rollout")
    source.add_argument(
        "--seed-from-data", choices=("train", "test"), help="seed from this split of the run's prepared data"
    )
    parser.add_argument(
        "--keep-bones",
        action="store_true",
        help="after each generator call, rescale every bone to its length in the seed (directions kept), so "
        "bone-length drift cannot compound over long horizons; off by default (the network's own output)",
    )
    parser.add_argument("--diagnostics", type=Path, help="also write per-second diagnostics (JSON)")
    parser.add_argument("--device", default="cpu", help="cpu (default), cuda, mps or auto")
    parser.add_argument("--out", type=Path, required=True, help="output .npz file")
    parser.set_defaults(handler=run_generate)


def _check_output(path: Path, suffix: str) -> None:
    from motionsynth.core.atomic import check_parent

    if path.suffix.lower() != suffix:
        raise MotionsynthError(f"--out must end in {suffix}, got {path}")
    check_parent(path)


def _seeds(args, synthesizer, labels):
    import numpy as np

    if args.seed_motion:
        from motionsynth.api import load
        from motionsynth.data.preprocess import canonicalise, resample

        _, fps = synthesizer.default_seeds(labels, 1, np.random.default_rng(0))
        motion = resample(canonicalise(load(args.seed_motion, skeleton="bml15")), fps)
        prior = synthesizer.config.model.prior
        if motion.num_frames < prior:
            raise MotionsynthError(
                f"{args.seed_motion}: {motion.num_frames} frames at {fps:g} fps; a seed needs {prior}"
            )
        seed = synthesizer.normaliser.transform(motion.positions[:prior]).reshape(1, prior, -1)
        return np.repeat(seed, args.count, axis=0), fps
    if args.seed_from_data:
        from motionsynth.data.prepare import load_prepared
        from motionsynth.training.run import prepared_path

        data = load_prepared(prepared_path(args.run))
        mask = data.split == args.seed_from_data
        for field, value in labels.items():
            mask &= data.labels[field] == value
        index = np.flatnonzero(mask)
        if index.size == 0:
            raise MotionsynthError(f"the run's {args.seed_from_data} split has no windows labelled {labels}")
        chosen = np.random.default_rng(args.seed).choice(index, size=args.count)
        prior = synthesizer.config.model.prior
        windows = synthesizer.normaliser.transform(data.windows[chosen, :prior]).reshape(args.count, prior, -1)
        return windows, float(np.median(data.fps[index]))
    return None, None


def run_generate(args: argparse.Namespace) -> int:
    from motionsynth.api import save
    from motionsynth.generation import Synthesizer

    _check_output(args.out, ".npz")
    if args.diagnostics:
        _check_output(args.diagnostics, ".json")
    if not (args.run / "config.json").is_file():
        raise MotionsynthError(f"{args.run} is not a run folder (no config.json)")
    synthesizer = Synthesizer.from_run(args.run, device=args.device)
    timeline = None
    if args.timeline is not None:
        from motionsynth.generation.timeline import parse_timeline

        if args.action or args.affect:
            raise MotionsynthError("--timeline gives the actions and affects; leave out --action and --affect")
        timeline = parse_timeline(args.timeline)
        labels = synthesizer.labels_for(timeline[0].action, timeline[0].affect)
    else:
        labels = synthesizer.labels_for(args.action, args.affect)
    seeds, fps = _seeds(args, synthesizer, labels)
    motions = synthesizer.sample(
        action=args.action,
        affect=args.affect,
        seconds=args.seconds,
        count=args.count,
        seed=args.seed,
        seeds=seeds,
        fps=fps,
        keep_bones=args.keep_bones,
        timeline=timeline,
        blend_chunks=args.blend_chunks,
    )
    save(motions, args.out)
    print(
        f"wrote {len(motions)} motions of {motions[0].num_frames} frames ({motions[0].duration:.1f} s at {motions[0].fps:.4g} fps) to {args.out}"
    )
    for segment in motions[0].metadata.get("timeline", []):
        print(f"  {segment['action']}{'@' + segment['affect'] if segment['affect'] else ''}: "
              f"{segment['start_s']:.2f}-{segment['end_s']:.2f} s (frames {segment['start_frame']}-{segment['end_frame']})")  # fmt: skip
    if args.diagnostics:
        from motionsynth.core.atomic import write_bytes_atomic
        from motionsynth.evaluation.metrics import per_second_diagnostics

        rows = [per_second_diagnostics(m) for m in motions]
        write_bytes_atomic(args.diagnostics, json.dumps({"motions": rows}, indent=1).encode())
        last = rows[0][-1]
        print(
            f"diagnostics: {args.diagnostics} (last second of motion 0: bone error {last['bone_length_error']:.3f}, energy {last['motion_energy_m_per_s']:.3f} m/s)"
        )
    return 0
