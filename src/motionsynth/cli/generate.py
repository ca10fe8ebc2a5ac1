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
    parser.add_argument(
        "--transition", choices=("reseed", "control"), default="reseed",
        help="with --timeline: reseed (default: each new segment eases from the last pose into a stored seed of its "
        "labels, then the generator continues) or control (only the control vector changes)",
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
    parser.add_argument(
        "--temperature",
        type=float,
        default=1.0,
        help="spread of the generator's noise: 1 as trained (default), 0 its mean motion, above 1 wilder",
    )
    parser.add_argument(
        "--weights", choices=("average", "raw"), default="average",
        help="the generator's weight average (default, when the run kept one) or its raw weights",
    )  # fmt: skip
    parser.add_argument("--diagnostics", type=Path, help="also write per-second diagnostics (JSON)")
    parser.add_argument("--device", default="cpu", help="cpu (default), cuda, mps or auto")
    parser.add_argument(
        "--shard-size", type=int, default=1000, metavar="N",
        help="with more than N motions, generate N at a time in bounded memory and write each batch as its own "
        "NPZ shard into the --out folder (default 1000); a rerun continues after the last complete shard",
    )  # fmt: skip
    parser.add_argument(
        "--out", type=Path, required=True, help="output .npz file (a folder for more than --shard-size)"
    )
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

        return synthesizer.seeds_from(load(args.seed_motion, skeleton="bml15"), labels, args.count)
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

    if not 1 <= args.shard_size <= 100000:
        raise MotionsynthError(f"--shard-size must be between 1 and 100000, got {args.shard_size}")
    if args.count > args.shard_size:
        return _generate_shards(args)
    _check_output(args.out, ".npz")
    if args.diagnostics:
        _check_output(args.diagnostics, ".json")
    if not (args.run / "config.json").is_file():
        raise MotionsynthError(f"{args.run} is not a run folder (no config.json)")
    synthesizer = Synthesizer.from_run(args.run, device=args.device, weights=args.weights)
    timeline = _timeline(args)
    first = timeline[0] if timeline else None
    labels = (
        synthesizer.labels_for(first.action, first.affect)
        if first
        else synthesizer.labels_for(args.action, args.affect)
    )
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
        transition=args.transition,
        temperature=args.temperature,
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


def _generate_shards(args: argparse.Namespace) -> int:
    """More motions than one shard: ``--shard-size`` at a time, each written atomically as
    ``part-NNNNN.npz`` in the --out folder, so memory stays bounded, an interrupted run leaves
    only complete shards, and running the same command again continues after them."""
    import shutil
    import time

    from motionsynth.api import save
    from motionsynth.core.atomic import write_bytes_atomic
    from motionsynth.generation import Synthesizer

    if args.out.suffix.lower() == ".npz":
        raise MotionsynthError(
            f"{args.count} motions are written as shards of {args.shard_size}: give a folder as --out, not {args.out.name}"
        )
    if args.diagnostics or args.seed_motion or args.seed_from_data:
        raise MotionsynthError(
            "sharded generation takes the checkpoint's seeds only (no --diagnostics, --seed-motion, --seed-from-data)"
        )
    if not (args.run / "config.json").is_file():
        raise MotionsynthError(f"{args.run} is not a run folder (no config.json)")
    synthesizer = Synthesizer.from_run(args.run, device=args.device, weights=args.weights)
    settings = {k: str(v) for k, v in vars(args).items() if k not in ("handler", "out", "device")}
    manifest = args.out / "generate.json"
    if manifest.is_file() and json.loads(manifest.read_text()) != settings:
        raise MotionsynthError(f"{args.out} holds shards made with other settings; use another --out")
    shards = -(-args.count // args.shard_size)
    probe = synthesizer.sample(count=min(2, args.count), seed=args.seed, **_options(args))  # checks labels, length
    per_motion = probe[0].positions.nbytes + probe[0].positions.shape[0] * probe[0].positions.shape[1]
    done = {p.name for p in args.out.glob("part-*.npz")} if args.out.is_dir() else set()
    left = (shards - len(done)) * min(args.count, args.shard_size) * per_motion
    args.out.mkdir(parents=True, exist_ok=True)
    free = shutil.disk_usage(args.out).free
    if left > 0.95 * free:
        raise MotionsynthError(
            f"{args.out}: the motions need about {left / 1e6:.0f} MB and the disk has {free / 1e6:.0f} MB free"
        )
    write_bytes_atomic(manifest, json.dumps(settings, indent=1).encode())
    print(f"{args.count} motions in {shards} shards of up to {args.shard_size} into {args.out} "
          f"(about {left / 1e6:.0f} MB to write; {len(done)} shards already there)", flush=True)  # fmt: skip
    started = time.time()
    made = 0
    skip = {int(name[5:10]) for name in done}
    for number, motions in synthesizer.sample_batches(args.count, args.shard_size, seed=args.seed, skip=skip,
                                                      **_options(args)):  # fmt: skip
        size = len(motions)
        save(motions, args.out / f"part-{number:05d}.npz")
        made += 1
        elapsed = time.time() - started
        remaining = elapsed / made * (shards - len(done) - made)
        print(
            f"shard {number + 1}/{shards}: {size} motions, {elapsed:.0f} s elapsed, about {remaining:.0f} s to go",
            flush=True,
        )
    print(f"wrote {args.count} motions to {args.out} (read them with motionsynth.load_many('{args.out}'))")
    return 0


def _timeline(args) -> list | None:
    """--timeline's segments (None without one); --action / --affect beside it are refused."""
    if args.timeline is None:
        return None
    from motionsynth.generation.timeline import parse_timeline

    if args.action or args.affect:
        raise MotionsynthError("--timeline gives the actions and affects; leave out --action and --affect")
    return parse_timeline(args.timeline)


def _options(args) -> dict:
    """The keywords of ``Synthesizer.sample`` that a sharded run's command line gives."""
    return dict(action=args.action, affect=args.affect, seconds=args.seconds, keep_bones=args.keep_bones,
                timeline=_timeline(args), blend_chunks=args.blend_chunks, transition=args.transition,
                temperature=args.temperature)  # fmt: skip
