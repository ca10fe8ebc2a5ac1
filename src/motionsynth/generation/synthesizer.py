"""Load a run's generator from its checkpoint alone and roll it out."""

from __future__ import annotations

from collections.abc import Container, Iterator, Mapping
from pathlib import Path

import numpy as np
import torch

from motionsynth.core.errors import LabelError
from motionsynth.core.skeleton import bone_lengths, set_bone_lengths
from motionsynth.data.dataset import pose_sequences_to_motions
from motionsynth.models import build_generator, rollout
from motionsynth.training.distributed import select_device
from motionsynth.training.run import read_run


class Synthesizer:
    """A trained generator with its normaliser, control vocabulary and skeleton.

    Example:
        >>> import tempfile, motionsynth
        >>> folder = tempfile.mkdtemp()
        >>> motions = motionsynth.load_many("synthetic:subjects=4,seed=0")
        >>> data = motionsynth.prepare(motions, motionsynth.PrepareOptions(test_fraction=0.25), progress=False)
        >>> prepared = motionsynth.save_prepared(data, f"{folder}/prepared")
        >>> config = motionsynth.Config.from_toml("smoke", ["train.iterations=2"])  # tiny: seconds on a CPU
        >>> run = motionsynth.train(config, prepared, f"{folder}/runs", progress=False)
        >>> synthesizer = motionsynth.Synthesizer.from_run(run)
        >>> walks = synthesizer.sample(action="walk", seconds=5, count=2, seed=0)
        >>> len(walks), walks[0].labels, round(walks[0].duration, 1)
        (2, {'action': 'walk'}, 5.0)
    """

    def __init__(self, run: str | Path, device: str = "cpu", step: int | None = None, weights: str = "average") -> None:
        if weights not in ("average", "raw"):
            raise LabelError(f"weights must be 'average' or 'raw', got {weights!r}")
        self.run = Path(run)
        self.config, self.normaliser, self.spec, self.skeleton, payload = read_run(self.run, step)
        self.payload = payload
        self.step = int(payload["step"])
        self.device = select_device(device)
        self.generator = build_generator(self.config.model).to(self.device)
        networks = payload["trainer"]["networks"]
        self.weights = "average" if weights == "average" and "generator_ema" in networks else "raw"
        self.generator.load_state_dict(networks["generator_ema" if self.weights == "average" else "generator"])
        self.generator.eval()

    @classmethod
    def from_run(
        cls, run: str | Path, device: str = "cpu", step: int | None = None, weights: str = "average"
    ) -> Synthesizer:
        """The run's generator at its latest checkpoint (or at ``step``); ``weights``:
        "average" (the weight average, when the run kept one; the default) or "raw".

        Example::

            synthesizer = motionsynth.Synthesizer.from_run("quickstart/runs/00000-improved")
            walks = synthesizer.sample(action="walk", seconds=30, count=4, temperature=0.5)
        """
        return cls(run, device, step, weights)

    def control(self, labels: Mapping[str, str]) -> np.ndarray:
        """(Y,) one-hot control for labels such as {"action": "walk"}; unknown ones list the valid."""
        missing = [f for f in self.spec.fields if f not in labels]
        if missing:
            raise LabelError(
                f"this run is conditioned on {', '.join(self.spec.fields)}; give {', '.join(missing)} too (valid {missing[0]}s: {', '.join(self.spec.vocab[missing[0]])})"
            )
        return self.spec.encode(labels)

    def continue_normalised(
        self,
        prior: np.ndarray,
        control: np.ndarray,
        steps: int,
        seed: int = 0,
        keep_bones: bool = False,
        temperature: float = 1.0,
        keep: int | None = None,
    ) -> np.ndarray:
        """Normalised seeds (B, P, C) and controls (B, Y), or one per call (B, steps, Y), ->
        (B, steps * F, C) generated frames.

        ``keep_bones``: after each generator call, rescale every bone to its mean length in the
        seed (directions kept) before the frames are kept and fed back, so bone-length errors
        cannot compound over long horizons. Off, the network's own output is returned.
        ``keep``: each call keeps only its first ``keep`` frames (``rollout``'s; for analysis,
        ``benchmarks/bench_hop.py``), with a (B, Y) control."""
        noise_size = self.config.model.noise_inputs
        generator = torch.Generator().manual_seed(seed)
        prior_t = torch.as_tensor(prior, dtype=torch.float32, device=self.device)
        control_t = torch.as_tensor(control, dtype=torch.float32, device=self.device)
        scale = temperature
        noise = (
            (lambda _: scale * torch.randn(len(prior_t), noise_size, generator=generator).to(self.device))
            if noise_size
            else None
        )
        correct = self._bone_keeper(prior) if keep_bones else None
        with torch.no_grad():
            return rollout(self.generator, prior_t, control_t, steps, noise, correct, keep).cpu().numpy()

    def _bone_keeper(self, prior: np.ndarray):
        """A rollout correction that holds each sample's bones at their mean length in its seed."""
        joints = self.skeleton.num_joints

        def positions(frames: np.ndarray) -> np.ndarray:
            return self.normaliser.inverse(frames).reshape(*frames.shape[:2], joints, 3)

        reference = bone_lengths(positions(prior).astype(np.float64), self.skeleton.bones).mean(axis=1)

        def correct(future: torch.Tensor) -> torch.Tensor:
            fixed = set_bone_lengths(positions(future.cpu().numpy()), self.skeleton, reference[:, None])
            normalised = self.normaliser.transform(fixed.reshape(*future.shape).astype(np.float32))
            return torch.as_tensor(normalised, dtype=future.dtype, device=future.device)

        return correct

    def labels_for(self, action: str | None = None, affect: str | None = None) -> dict:
        """Validated labels for the fields this run conditions on."""
        given = {k: v for k, v in (("action", action), ("affect", affect)) if v is not None}
        for field, value in given.items():
            if field not in self.spec.fields:
                raise LabelError(f"this run is not conditioned on {field} (it uses {', '.join(self.spec.fields)})")
            self.spec.index(field, value)
        return given

    def default_seeds(
        self, labels: Mapping[str, str], count: int, rng: np.random.Generator
    ) -> tuple[np.ndarray, float]:
        """``count`` training seeds stored in the checkpoint for these labels, and their fps:
        seeds of exactly these labels where the checkpoint keeps them per combination (runs
        conditioned on several fields), else of the first field's value."""
        prior, fps = self.seed_bank(labels)
        return prior[rng.integers(0, len(prior), size=count)], fps

    def seed_bank(self, labels: Mapping[str, str]) -> tuple[np.ndarray, float]:
        """Every normalised seed (N, P, C) the checkpoint stores for these labels, and their fps
        (see :meth:`default_seeds`)."""
        bank = self.payload.get("seeds", {})
        fields = bank.get("fields", [])
        combined = bank.get("combined", {})
        if combined and all(f in labels for f in fields):
            key = "|".join(str(labels[f]) for f in fields)
            if key in combined:
                return combined[key]["prior"].numpy(), float(combined[key]["fps"])
        field = bank.get("field")
        key = labels.get(field) if field else None
        if key is None or key not in bank.get("values", {}):
            raise LabelError(
                f"the checkpoint stores seeds per {field}; give --{field} (valid: {', '.join(bank.get('values', {}))})"
            )
        return bank["values"][key]["prior"].numpy(), float(bank["values"][key]["fps"])

    def _reseed(self, labels: list[dict]):
        """The reseed transition of a timeline: into segment i, ease from the take's last pose
        into the stored seed of segment i's labels whose first pose is nearest it."""
        from motionsynth.generation.timeline import transition_frames

        def reseed(i: int, history: np.ndarray) -> np.ndarray:
            bank = self.seed_bank(labels[i])[0]  # (N, P, C)
            nearest = np.linalg.norm(bank[None, :, 0] - history[:, None, -1], axis=-1).argmin(axis=1)
            shape = (*history.shape[:2], self.skeleton.num_joints, 3)
            metres = [self.normaliser.inverse(x).reshape(shape) for x in (history, bank[nearest])]
            frames = transition_frames(metres[0], metres[1], self.skeleton)
            return self.normaliser.transform(frames).reshape(history.shape)

        return reseed

    def seeds_from(self, motion, labels: Mapping[str, str], count: int = 1) -> tuple[np.ndarray, float]:
        """Normalised seeds (count, P, C) from a real Motion's first P frames, prepared as the
        training windows were: mapped to bml15, canonicalised, resampled to the labels' training
        frame rate (as ``generate --seed-motion`` does); and that rate."""
        from motionsynth.data.preprocess import canonicalise, resample
        from motionsynth.formats.jointmap import map_to_bml15

        _, fps = self.default_seeds(labels, 1, np.random.default_rng(0))
        moved = resample(canonicalise(map_to_bml15(motion)), fps)
        prior = self.config.model.prior
        if moved.num_frames < prior:
            raise LabelError(
                f"{motion.source or 'the seed motion'}: {moved.num_frames} frames at {fps:g} fps; a seed needs {prior}"
            )
        seed = self.normaliser.transform(moved.positions[:prior]).reshape(1, prior, -1)
        return np.repeat(seed, count, axis=0), fps

    def sample(
        self,
        *,
        action: str | None = None,
        affect: str | None = None,
        seconds: float = 10.0,
        count: int = 1,
        seed: int = 0,
        seeds: np.ndarray | None = None,
        fps: float | None = None,
        keep_bones: bool = False,
        timeline=None,
        blend_chunks: int = 0,
        transition: str = "reseed",
        temperature: float = 1.0,
    ) -> list:
        """``count`` motions of ``seconds`` (seed frames included) for the given labels, or
        through a ``timeline`` of actions and affects as one continuous take.

        Args:
            seeds: a real Motion whose first frames seed every sample (prepared as the
                training windows were: :meth:`seeds_from`), or normalised seeds (count, P, C)
                at ``fps``; default: training seeds stored in the checkpoint for the labels
                (a timeline: its first segment's).
            temperature: the spread of the generator's noise (1: as trained; 0: its mean
                motion; a deterministic LSTM ignores it).
            keep_bones: hold bone lengths at the seed's (see ``continue_normalised``).
            timeline: ``"walk:4,knock:3,walk@sad:5"`` (seconds per segment), or Segments /
                (action, seconds[, affect]) tuples; replaces action, affect and seconds.
            blend_chunks: with a timeline, blend the control linearly over this many
                generator calls after each boundary (0: switch at once).
            transition: with a timeline, ``"reseed"`` (each new segment eases from the last
                pose into a stored seed of its labels, then the generator continues) or
                ``"control"`` (only the control changes; docs/generation.md compares them).
        Returns:
            Motions in metres (canonical frame) with labels, model, run, step and seed in
            their metadata; a timeline's motions carry ``metadata["timeline"]`` (each
            segment's labels, start and end frame and second) and the label ``timeline``.

        Example:
            >>> import tempfile, motionsynth
            >>> folder = tempfile.mkdtemp()
            >>> motions = motionsynth.load_many("synthetic:subjects=4,seed=0")
            >>> data = motionsynth.prepare(motions, motionsynth.PrepareOptions(test_fraction=0.25), progress=False)
            >>> prepared = motionsynth.save_prepared(data, f"{folder}/prepared")
            >>> config = motionsynth.Config.from_toml("smoke", ["train.iterations=2"])  # tiny: seconds on a CPU
            >>> run = motionsynth.train(config, prepared, f"{folder}/runs", progress=False)
            >>> takes = motionsynth.Synthesizer.from_run(run).sample(timeline="walk:2,knock:3", count=2)
            >>> [(s["action"], s["start_s"] < s["end_s"]) for s in takes[0].segments]
            [('walk', True), ('knock', True)]
        """
        if not (np.isfinite(temperature) and temperature >= 0):
            raise LabelError(f"temperature must be 0 or more, got {temperature}")
        if count < 1 or count > 100000:
            raise LabelError(f"count must be between 1 and 100000, got {count}")
        if seeds is not None and hasattr(seeds, "positions"):  # a Motion
            first = as_first_labels(timeline, action, affect, self)
            seeds, fps = self.seeds_from(seeds, first, count)
        if timeline is not None:
            return self._sample_timeline(timeline, count, seed, seeds, fps, keep_bones, blend_chunks, transition,
                                         temperature)  # fmt: skip
        labels = self.labels_for(action, affect)
        one_hot = self.control(labels)  # refuses missing fields, listing their valid values
        rng = np.random.default_rng(seed)
        if seeds is None:
            seeds, fps = self.default_seeds(labels, count, rng)
        frames = int(round(seconds * fps))
        c = self.config.model
        if not (np.isfinite(seconds) and seconds > 0) or frames <= c.prior or frames > 10**6:
            raise LabelError(
                f"--seconds must give more than the {c.prior} seed frames and at most a million frames at {fps:g} fps; got {seconds}"
            )
        steps = -(-(frames - c.prior) // c.future)
        control = np.repeat(one_hot[None], len(seeds), axis=0)
        generated = self.continue_normalised(seeds, control, steps, seed=seed, keep_bones=keep_bones,
                                             temperature=temperature)  # fmt: skip
        sequences = np.concatenate([seeds, generated], axis=1)[:, :frames]
        return self.to_motions(
            sequences, [dict(labels)] * len(seeds), [fps] * len(seeds), seed=seed, seed_frames=c.prior,
            keep_bones=keep_bones, temperature=temperature, weights=self.weights,
        )  # fmt: skip

    def sample_batches(self, count: int, batch_size: int = 1000, *, seed: int = 0, skip: Container[int] = (),
                       **options) -> Iterator[tuple[int, list]]:  # fmt: skip
        """``count`` motions in batches of at most ``batch_size``, so memory holds one batch:
        yields (k, motions) for batch k = 0, 1, ..., drawn with seed ``seed + k``, exactly as
        ``motionsynth generate --count N --shard-size B`` makes its shard k; batches in
        ``skip`` are left out (a stopped loop continues with the ones it has). ``options``: those
        of :meth:`sample` (action, seconds, timeline, ...).

        Example:
            >>> import tempfile, motionsynth
            >>> folder = tempfile.mkdtemp()
            >>> data = motionsynth.prepare(motionsynth.load_many("synthetic:subjects=4,seed=0"),
            ...                            motionsynth.PrepareOptions(test_fraction=0.25), progress=False)
            >>> config = motionsynth.Config.from_toml("smoke", ["train.iterations=2"])
            >>> run = motionsynth.train(config, motionsynth.save_prepared(data, f"{folder}/p"), folder, progress=False)
            >>> synthesizer = motionsynth.Synthesizer.from_run(run)
            >>> for k, walks in synthesizer.sample_batches(5, batch_size=2, action="walk", seconds=2):
            ...     motionsynth.save(walks, f"{folder}/walks-{k}.npz")
            >>> [len(motionsynth.load_many(f"{folder}/walks-{k}.npz")) for k in range(3)]
            [2, 2, 1]
        """
        if batch_size < 1 or count < 1:
            raise LabelError(f"count and batch_size must be at least 1, got {count} and {batch_size}")
        for k in range(-(-count // batch_size)):
            if k not in skip:
                yield k, self.sample(count=min(batch_size, count - k * batch_size), seed=seed + k, **options)

    def _sample_timeline(self, timeline, count, seed, seeds, fps, keep_bones, blend_chunks, transition,
                         temperature) -> list:  # fmt: skip
        from motionsynth.generation.timeline import TRANSITIONS, as_segments, roll

        if transition not in TRANSITIONS:
            raise LabelError(f"transition must be one of {', '.join(TRANSITIONS)}, got {transition!r}")
        segments = as_segments(timeline)
        labels = [self.labels_for(s.action, s.affect) for s in segments]
        controls = np.stack([self.control(x) for x in labels])  # refuses unknown or missing labels
        rng = np.random.default_rng(seed)
        rates = [self.default_seeds(x, 1, rng)[1] for x in labels]  # each action's training frame rate
        if seeds is None:
            seeds, fps = self.default_seeds(labels[0], count, np.random.default_rng(seed))
        c = self.config.model
        noise_size = c.noise_inputs
        generator = torch.Generator().manual_seed(seed)
        correct = self._bone_keeper(seeds) if keep_bones else None

        def call(history: np.ndarray, control: np.ndarray) -> np.ndarray:
            noise = (temperature * torch.randn(len(history), noise_size, generator=generator)).to(self.device) \
                if noise_size else None  # fmt: skip
            with torch.no_grad():
                x = torch.as_tensor(history, device=self.device)
                future = self.generator(x, torch.as_tensor(control, device=self.device), noise)
                future = future if correct is None else correct(future)
            return future.cpu().numpy()

        out_fps = max(rates)
        reseed = self._reseed(labels) if transition == "reseed" else None
        take, records = roll(call, seeds, fps, segments, controls, rates, c.prior, c.future, blend_chunks, out_fps,
                             reseed, c.context)  # fmt: skip
        text = ",".join(f"{s.action}{'@' + s.affect if s.affect else ''}:{s.seconds:g}" for s in segments)
        return self.to_motions(
            take, [{"timeline": text}] * len(seeds), [out_fps] * len(seeds), seed=seed,
            seed_frames=int(round(c.prior / fps * out_fps)),
            keep_bones=keep_bones, timeline=records, blend_chunks=blend_chunks, transition=transition,
            temperature=temperature,
            weights=self.weights,
        )  # fmt: skip

    def to_motions(self, sequences: np.ndarray, labels: list[dict], fps: list[float], **metadata) -> list:
        """Normalised (B, T, C) -> Motions in metres, with model, run and step in metadata."""
        info = {"model": self.config.model.kind, "run": str(self.run), "step": self.step, **metadata}
        return pose_sequences_to_motions(
            sequences, self.normaliser, self.skeleton, fps=fps, labels=labels, metadata=info
        )


def as_first_labels(timeline, action, affect, synthesizer: Synthesizer) -> dict:
    """The labels whose training frame rate a seed motion is resampled to: the timeline's first
    segment's, or the action and affect asked for."""
    if timeline is not None:
        from motionsynth.generation.timeline import as_segments

        first = as_segments(timeline)[0]
        return synthesizer.labels_for(first.action, first.affect)
    return synthesizer.labels_for(action, affect)


def generate_for_windows(
    synthesizer: Synthesizer, data, index: np.ndarray, seed: int = 0, keep: int | None = None
) -> np.ndarray:
    """(len(index), W - P, J, 3) metres: each window's continuation of its first P frames,
    conditioned on that window's labels (``data``: a PreparedData); ``keep`` as in
    ``Synthesizer.continue_normalised``."""
    c = synthesizer.config.model
    steps = -(-(data.windows.shape[1] - c.prior) // c.future)
    spec = synthesizer.spec
    pieces = []
    for start in range(0, len(index), 1024):
        idx = index[start : start + 1024]
        seeds = synthesizer.normaliser.transform(data.windows[idx, : c.prior]).reshape(len(idx), c.prior, -1)
        control = np.stack([spec.encode({f: str(data.labels[f][i]) for f in spec.fields}) for i in idx])
        generated = synthesizer.continue_normalised(seeds, control, steps, seed=seed + start, keep=keep)
        frames = data.windows.shape[1] - c.prior
        pieces.append(synthesizer.normaliser.inverse(generated[:, :frames]).reshape(len(idx), frames, -1, 3))
    return np.concatenate(pieces).astype(np.float32)
