"""The improved trainer: the generator learns on its own multi-chunk rollouts.

Differences from Algorithm 1 (training/trainers.py, kept as the paper's):
- each training sequence is a real seed (P frames) and ``train.rollout_chunks`` generator
  calls (4 x 25 frames: the paper's whole 125-frame window), rolled out with gradients
  through every chunk, the first one after the real seed included;
- the critic (models/kinematic.py ``SequenceCritic``) scores the whole sequence, conditioned
  on the control vector, with velocity and acceleration channels, so seams and jitter are
  judged;
- a share ``train.replay`` of each batch's seeds are the last frames of the generator's own
  earlier rollouts: the critic then judges motion that has already run for several chunks,
  which is where long rollouts drift (exposure bias; acLSTM and MotionVAE train on their
  own outputs for the same reason); with ``train.replay_depth``, the ends are drawn in
  proportion to how many rollouts deep they are, so training reaches further into a run;
- with ``train.replay_critic``, a second critic judges the rollouts from replayed seeds and the
  first only those from real seeds, so the one that judges the short horizon after a real seed
  spends nothing on telling generated seeds from real ones;
- with ``train.critic_seed_frames``, the critic sees only the seed's last frames before the
  rollout, so a replayed seed, which it could tell from a real one, does not decide its score;
- real sequences are mirrored left/right with probability ``train.mirror``;
- the classifier (Eq. 11) is applied to every 25-frame chunk, or (``loss.classification_windows
  = "shifted"``) to 25-frame windows that start a random 0-24 frames before each chunk, so
  that it also judges the seams;
- the blend term (Eq. 10) can judge every seam of the rollout (``loss.blend_seams``);
- with ``loss.phase``, each control's mean joint speed at each frame of the chunk is asked to
  be the same at every frame, as it is in real motion, which has no seams.
- with ``loss.diversity``, the generator step's second half-batch repeats the first half's
  seeds with other noise, and the diversity-sensitive term (DSGAN) asks each pair to differ:
  without it the trained generator all but ignores its noise (docs/improved-model.md).
- with ``loss.reconstruction``, a share of the rollouts from real seeds take their bottleneck
  noise from a posterior encoder of the real window and are asked to rebuild it (BicycleGAN's
  cVAE-GAN), so every real future of a seed has noise that leads to it; with
  ``model.learned_prior`` the KL is from the Gaussian the generator reads from each call's seed,
  which sampling then draws from (a conditional prior).
Bone lengths need no loss: the kinematic generator cannot change them.
"""

from __future__ import annotations

from collections import defaultdict
from collections.abc import Sequence

import torch
from torch.nn.parallel import DistributedDataParallel

from motionsynth.core.errors import TrainingError
from motionsynth.core.skeleton import BEND_HEIGHT, CONTACT_HEIGHT
from motionsynth.models import ControlClassifier, Rollout, SequenceCritic
from motionsynth.models.posterior import PosteriorEncoder, kl_between, kl_to_standard_normal
from motionsynth.models.rollout import calls_for
from motionsynth.training import losses
from motionsynth.training.config import Config
from motionsynth.training.distributed import Context
from motionsynth.training.source import PairSource
from motionsynth.training.trainers import AdversarialTrainer, _finite, _frozen, _gradient_norm, average_updates


def _length(vectors: torch.Tensor) -> torch.Tensor:
    """The Euclidean length over the last axis, with a finite gradient at zero (a joint that
    does not move, bones in line)."""
    return vectors.square().sum(dim=-1).add(1e-12).sqrt()


class RolloutTrainer(AdversarialTrainer):
    kind = "rollout"
    critic_class = SequenceCritic

    def __init__(
        self,
        config: Config,
        source: PairSource,
        context: Context,
        *,
        mirror: Sequence[int],
        ankles: Sequence[int] = (),
        wrists: Sequence[int] = (),
        angles: Sequence[tuple[int, int, int]] = (),
        **networks,
    ) -> None:
        """``networks``: AdversarialTrainer's keywords (bones, mean, std, fields); ``mirror``: the
        skeleton's left/right joint map; ``ankles``: its ankle joints (``loss.contact``, and with
        ``wrists``, its wrist joints, ``loss.posture``);
        ``angles``: its joint angles as (a, joint, b) triplets (``loss.phase``)."""
        super().__init__(config, source, context, **networks)
        if config.loss.contact and not ankles:
            raise TrainingError("loss.contact needs a skeleton with ankle joints (left_ankle, right_ankle)")
        self.ankles = list(ankles)
        if config.loss.posture and not (ankles and wrists):
            raise TrainingError("loss.posture needs a skeleton with ankle and wrist joints (left_/right_ankle, _wrist)")
        self.wrists = list(wrists)
        if config.loss.phase and config.loss.phase_of == "angle" and not angles:
            raise TrainingError("loss.phase of joint angles needs the skeleton's angle triplets")
        self.angles = torch.as_tensor(list(angles), dtype=torch.long, device=context.device).view(-1, 3)
        self.phase_channels = torch.as_tensor(config.loss.phase_channels, dtype=torch.long, device=context.device)
        self.contact_weights = torch.as_tensor(config.loss.contact_weights, device=context.device)
        t = config.train
        expected = config.model.prior + t.rollout_chunks * config.model.future
        if source.prior + source.future != expected:
            raise TrainingError(
                f"the rollout trainer needs sequences of {expected} frames, got {source.prior + source.future}"
            )
        # the whole rollout as one module: under DDP, one forward covers every chunk
        self.rollout = Rollout(self.networks["generator"], t.rollout_chunks)  # unwrapped: no-grad rollouts
        self.wrapped["rollout"] = (
            DistributedDataParallel(self.rollout, device_ids=self._device_ids())
            if context.distributed
            else self.rollout
        )
        if config.loss.twin:  # TAC-GAN (Gong et al., NeurIPS 2019): learns the generated chunks' labels
            self._add("twin", ControlClassifier(config.model), t.lr, (t.beta1, t.beta2))
        if t.replay_critic:  # the rollouts from replayed seeds get a critic of their own
            self._add("replay_critic", SequenceCritic(config.model), t.critics_lr, (t.beta1, t.beta2))
        if config.loss.reconstruction:  # BicycleGAN's cVAE-GAN: the encoder of the real window's noise
            self._add("posterior", PosteriorEncoder(config.model, t.rollout_chunks), t.lr, (t.beta1, t.beta2))
        self.mirror_order = torch.as_tensor(list(mirror), device=context.device)
        self.replay_seeds: torch.Tensor | None = None  # (R, P, C) the ends of earlier rollouts
        self.replay_controls: torch.Tensor | None = None
        self.replay_depths: torch.Tensor | None = None  # (R,) how many rollouts deep each end is

    # --- data ---------------------------------------------------------------------------

    def _mirrored(self, frames: torch.Tensor) -> torch.Tensor:
        """Left/right mirror of normalised (B, T, C) canonical motion: y -> -y, joints swapped."""
        metres = self._metres(frames)
        metres = metres[:, :, self.mirror_order] * torch.tensor([1.0, -1.0, 1.0], device=frames.device)
        return self._normalised(metres)

    def _real(self) -> tuple[torch.Tensor, torch.Tensor, torch.Tensor]:
        prior, future, control = self._batch()
        if self.config.train.mirror:
            flip = torch.rand(len(prior), generator=self.random).to(prior.device) < self.config.train.mirror
            if flip.any():
                both = torch.cat([prior, future], 1)
                both = torch.where(flip[:, None, None], self._mirrored(both), both)
                prior, future = both[:, : prior.shape[1]], both[:, prior.shape[1] :]
        return prior, future, control

    def _replaying(self, iteration: int) -> bool:
        """Whether seeds are replayed at ``iteration`` (0-based): from ``train.replay_from`` of
        the training to ``train.replay_until``, the share of ``train.iterations`` done or of
        ``train.max_seconds`` spent, whichever is further."""
        t = self.config.train
        return t.replay > 0 and t.replay_from <= self._done(iteration) < t.replay_until

    def _seeds(
        self, prior: torch.Tensor, control: torch.Tensor, iteration: int
    ) -> tuple[torch.Tensor, torch.Tensor, torch.Tensor]:
        """Real seeds with a share replaced by ends of earlier rollouts (and their controls), and
        (B,) how many rollouts deep each seed is (0: real)."""
        share = self.config.train.replay
        depth = torch.zeros(len(prior), dtype=torch.long, device=prior.device)
        if self.replay_seeds is None or not self._replaying(iteration):
            return prior, control, depth
        take = torch.rand(len(prior), generator=self.random).to(prior.device) < share
        pick = self._picks(len(prior))
        if pick is None:
            return prior, control, depth
        pick = pick.to(prior.device)
        seeds = torch.where(take[:, None, None], self.replay_seeds[pick], prior)
        controls = torch.where(take[:, None], self.replay_controls[pick], control)
        return seeds, controls, torch.where(take, self.replay_depths[pick], depth)

    def _picks(self, count: int) -> torch.Tensor | None:
        """``count`` rows of the replay buffer, drawn evenly, or with ``train.replay_depth`` = N
        in proportion to each end's depth among the ends under N rollouts deep, so that seeds
        reach about N rollouts into a run (the even draw's shares halve with each rollout of
        depth); None when no end is under N deep."""
        n = self.config.train.replay_depth
        if not n:
            return torch.randint(0, len(self.replay_seeds), (count,), generator=self.random)
        depth = self.replay_depths.cpu()
        weights = torch.where(depth < n, depth, torch.zeros_like(depth)).double()
        if not weights.sum():
            return None
        return torch.multinomial(weights, count, replacement=True, generator=self.random)

    def _remember(self, fake: torch.Tensor, control: torch.Tensor, depth: torch.Tensor) -> None:
        """Keeps the last prior frames of each rollout, its control and its depth (its seed's
        plus one), newest first, for the last 4 batches."""
        ends, controls, depths = fake[:, -self.config.model.prior :].detach(), control.detach(), depth + 1
        if self.replay_seeds is None:
            self.replay_seeds, self.replay_controls, self.replay_depths = ends, controls, depths
        else:
            keep = 4 * self.config.train.batch_size
            self.replay_seeds = torch.cat([ends, self.replay_seeds])[:keep]
            self.replay_controls = torch.cat([controls, self.replay_controls])[:keep]
            self.replay_depths = torch.cat([depths, self.replay_depths])[:keep]

    def _keep(self) -> int | None:
        """How many of each call's frames this rollout keeps: all (None), or with
        ``train.random_seams`` a count drawn from it to model.future, so that no call can count
        on its last frames being shown or its next call starting from them."""
        least, f = self.config.train.random_seams, self.config.model.future
        if not least:
            return None
        return int(torch.randint(least, f + 1, (1,), generator=self.random))

    def _noises(self, batch: int, keep: int | None = None) -> torch.Tensor | None:
        """(B, calls, noise inputs): the noise of every generator call of a rollout, or None."""
        calls = calls_for(self.config.train.rollout_chunks, self.config.model.future, keep)
        noise = [self._noise(batch) for _ in range(calls)]
        return None if noise[0] is None else torch.stack(noise, dim=1)

    def _rollout(self, rolled, seeds, control, noise: torch.Tensor | None = None, keep: int | None = None):
        return rolled(seeds, control, self._noises(len(seeds), keep) if noise is None else noise, keep)

    def _encoded(self, prior, future, fresh, control, noise, keep=None) -> tuple[torch.Tensor, torch.Tensor, tuple]:
        """``loss.reconstruction``: (noise, encoded rows, the posterior's (B, K, n) means and
        log-variances). A share ``loss.reconstruction_share`` of the rollouts from real seeds take
        their bottleneck noise from the posterior encoder of their real window, drawn with the
        reparameterisation; with ``keep`` (``_keep``) each call takes the code of the chunk of
        the real window it starts in."""
        n = self.config.model.noise
        draw = torch.rand(len(prior), generator=self.random).to(prior.device)
        rows = fresh & (draw < self.config.loss.reconstruction_share)
        mean, log_variance = self.wrapped["posterior"](torch.cat([prior, future], 1), control)
        epsilon = torch.randn(mean.shape, generator=self.random).to(mean.device)
        code = mean + (0.5 * log_variance).exp() * epsilon  # (B, K, n)
        if keep is not None:  # call j starts j x keep frames after the seed
            f = self.config.model.future
            starts = torch.arange(noise.shape[1], device=code.device) * keep // f
            code = code[:, starts.clamp_max(code.shape[1] - 1)]
        noise = torch.cat([torch.where(rows[:, None, None], code, noise[..., :n]), noise[..., n:]], dim=-1)
        return noise, rows, (mean, log_variance)

    def _kl(self, posterior: tuple, rows: torch.Tensor, priors: list | None) -> torch.Tensor:
        """The KL of the encoded rows' posterior, per chunk, from the standard normal or (with
        ``model.learned_prior``) from the Gaussian each of their generator calls read from its
        seed (``priors``: the calls' recorded (mean, log-variance), in rollout order). With
        ``loss.posterior_prior = "standard"`` the posterior's is from the standard normal and
        the learned prior's KL from the detached posterior is added, so that the prior fits
        the posterior without pulling it."""
        mean, log_variance = posterior
        if not priors:
            return kl_to_standard_normal(mean, log_variance)[rows]
        prior_mean, prior_log_variance = (torch.stack(v, dim=1) for v in zip(*priors, strict=True))
        if self.config.loss.posterior_prior == "learned":
            return kl_between(mean, log_variance, prior_mean, prior_log_variance)[rows]
        fitted = kl_between(mean.detach(), log_variance.detach(), prior_mean, prior_log_variance)
        return (kl_to_standard_normal(mean, log_variance) + fitted)[rows]

    @staticmethod
    def _reconstruction(fake, future, encoded, kl) -> dict[str, torch.Tensor]:
        """The encoded rollouts' mean absolute difference from their real windows (normalised
        frames) and the posterior's mean KL per chunk; both 0 when no rollout was encoded (the
        KL's sum over none, so that a learned prior stays in the graph, as DDP asks)."""
        if not encoded.any():
            return {"reconstruction": fake.new_zeros(()), "kl": kl.sum()}
        return {"reconstruction": (fake[encoded] - future[encoded, : fake.shape[1]]).abs().mean(), "kl": kl.mean()}

    @staticmethod
    def _paired(*tensors: torch.Tensor) -> list[torch.Tensor]:
        """The batch with its second half replaced by its first (an odd last one kept), so that
        samples i and h + i (h = B // 2) share seed, label and real window (``loss.diversity``)."""
        h = len(tensors[0]) // 2
        return [torch.cat([x[:h], x[:h], x[2 * h :]]) for x in tensors]

    # --- steps --------------------------------------------------------------------------

    def critic_step(self, iteration: int, norms: bool) -> dict:
        prior, future, real_control = self._real()
        seeds, control, depth = self._seeds(prior, real_control, iteration)
        with torch.no_grad():
            fake = self._rollout(self.rollout, seeds, control, keep=self._keep())
        real, generated = self._judged(prior, future), self._judged(seeds, fake)
        out = {}
        for name, rows in self._judges(depth == 0):
            out.update(
                self._judge(name, real[rows], generated[rows], real_control[rows], control[rows], iteration, norms)
            )
        if self.config.loss.twin:
            out.update(self._twin_update(fake, control, iteration, norms))
        return out

    def _judges(self, fresh: torch.Tensor) -> list[tuple[str, torch.Tensor]]:
        """Which critic judges which rows of the batch (``fresh``: (B,) whether each row's seed is
        real): ``critic`` all of them, or (with ``train.replay_critic``) the rows from real seeds,
        and ``replay_critic`` the rows from replayed ones; a critic with no rows is left out."""
        if not self.config.train.replay_critic:
            return [("critic", torch.ones_like(fresh))]
        return [(name, rows) for name, rows in (("critic", fresh), ("replay_critic", ~fresh)) if rows.any()]

    def _judged(self, seeds: torch.Tensor, frames: torch.Tensor) -> torch.Tensor:
        """The sequence a critic judges: the rollout (or real future) behind the last
        ``train.critic_seed_frames`` frames of its seed (-1: the whole seed)."""
        keep = self.config.train.critic_seed_frames
        return torch.cat([seeds if keep < 0 else seeds[:, seeds.shape[1] - keep :], frames], 1)

    def _judge(self, name, real, generated, real_control, control, iteration: int, norms: bool) -> dict:
        """One step of critic ``name`` on real sequences and generated ones (B each)."""
        # one pass over real and generated sequences (one forward per backward under DDP)
        sets = torch.arange(2, device=real.device).repeat_interleave(len(real))  # real, generated
        scores = self.wrapped[name](torch.cat([real, generated]), torch.cat([real_control, control]), sets)
        real_scores, fake_scores = scores.split(len(real))
        # interpolate between pairs of the same label: a generated sequence and a real one of its control
        epsilon = torch.rand(len(real), generator=self.random).to(real.device)
        same = (control == real_control).all(dim=1)
        mixed = losses.interpolate(real, generated, torch.where(same, epsilon, torch.zeros_like(epsilon)))
        penalty = _finite(
            losses.gradient_penalty(lambda m: self.networks[name](m, control), mixed),
            f"{name} gradient penalty",
            iteration,
        )
        return self._critic_update(real_scores, fake_scores, penalty, iteration, norms, name)

    def _adversarial(self, fresh: torch.Tensor, seeds: torch.Tensor, fake: torch.Tensor, control) -> torch.Tensor:
        """Eq. 8's first term over the whole batch, each rollout scored by the critic that judges
        its rows (``_judges``)."""
        sequence = self._judged(seeds, fake)
        scores = sequence.new_zeros(len(sequence))
        for name, rows in self._judges(fresh):
            scores = scores.index_put((rows,), self.networks[name](sequence[rows], control[rows]))
        return losses.generator_adversarial_loss(scores)

    def _twin_update(self, fake: torch.Tensor, control: torch.Tensor, iteration: int, norms: bool) -> dict:
        """``loss.twin``: one Adam step of the twin classifier on the critic step's generated
        chunks (the control classifier learns on real ones). The generator is asked to make
        them hard for the twin while easy for the control classifier, which removes the
        control classifier's pull away from its class boundaries (TAC-GAN)."""
        chunks, labels = self._chunks(fake, control)
        return self._classifier_update(chunks, labels, iteration, norms, name="twin", seen="generated")

    def _chunks(self, frames: torch.Tensor, control: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
        f = self.config.model.future
        chunks = frames.reshape(-1, f, frames.shape[-1])
        return chunks, control.repeat_interleave(frames.shape[1] // f, dim=0)

    def _shifts(self, batch: int) -> torch.Tensor | None:
        """``loss.classification_windows = "shifted"``: (B,) how many frames, 0 to model.future - 1,
        each rollout's classification windows start before its chunks; None when aligned."""
        if self.config.loss.classification_windows == "aligned":
            return None
        return torch.randint(0, self.config.model.future, (batch,), generator=self.random).to(self.context.device)

    def _windows(self, seeds, frames, control, shift: torch.Tensor | None) -> tuple[torch.Tensor, torch.Tensor]:
        """The classification term's windows of the frames behind ``seeds`` and their labels, as
        ``_chunks``: the chunks themselves when ``shift`` is None, else one window of model.future
        frames per chunk, starting ``shift`` frames before it, so that each window holds a seam
        (the first one the seam after the seed) and the chunk's ends are judged as its middle."""
        if shift is None:
            return self._chunks(frames, control)
        f, p = self.config.model.future, seeds.shape[1]
        sequence = torch.cat([seeds, frames], 1)
        starts = p - shift[:, None] + f * torch.arange(frames.shape[1] // f, device=frames.device)  # (B, chunks)
        index = (starts[..., None] + torch.arange(f, device=frames.device)).flatten(1)  # (B, chunks x f)
        windows = sequence.gather(1, index[..., None].expand(-1, -1, sequence.shape[-1]))
        return self._chunks(windows, control)

    def _blend(self, seeds, fake, unramped: Sequence[torch.Tensor] = (), keep: int | None = None) -> torch.Tensor:
        """Eq. 10 at the seam after the real seed or (``loss.blend_seams = "every"``) at every
        seam of the rollout, averaged: each chunk's first frame against the frames before it
        (the seams every ``keep`` frames where the rollout kept that many of each call).
        ``unramped`` (one (B, C) frame per chunk, from a generator with ``model.seam_ramp``)
        replaces each chunk's first frame: the ramp makes that frame exact, so the term judges
        the frame the decoder itself produced, which sets how far the ramp has to bend."""
        w, f, sequence = self.config.loss, keep or self.config.model.future, torch.cat([seeds, fake], 1)
        step = f if w.blend_seams == "every" else sequence.shape[1]
        starts = range(seeds.shape[1], sequence.shape[1], step)  # "first": the seam after the seed alone
        firsts = [unramped[(s - seeds.shape[1]) // f][:, None] if unramped else sequence[:, s:] for s in starts]
        return sum(losses.blend_loss(sequence[:, :s], z, w.blend_form) for s, z in zip(starts, firsts)) / len(starts)

    def _after_real_seeds(self, prior: torch.Tensor, future: torch.Tensor, fresh: torch.Tensor, fake: torch.Tensor):
        """The rollouts from real seeds (``fresh``, not replayed ones) beside the real windows they were
        seeded from, in metres: (seed, generated, real), the latter two with the seed's last
        frame in front so their first step is the seam; None when no seed is real."""
        if not fresh.any():
            return None
        last = prior[fresh, -1:]

        def metres(frames):
            return self._metres(torch.cat([last, frames[fresh]], 1))

        return self._metres(prior[fresh]), metres(fake), metres(future[:, : fake.shape[1]])

    def _speed(self, pieces, fake: torch.Tensor):
        """``loss.speed``'s term over ``_after_real_seeds``'s pieces: the mean absolute difference
        of log mean joint speed, chunk by chunk, between the rollout and the real window it was
        seeded from (how still or busy each chunk is, not what it does); 0 when none is real."""
        if pieces is None:
            return fake.new_zeros(())
        _, generated, real = pieces
        f = self.config.model.future

        def speeds(positions):  # (B, 1 + T, J, 3) metres -> (B, chunks) mean joint speed, metres per frame
            steps = positions.diff(dim=1).norm(dim=-1)
            return steps.mean(dim=-1).reshape(len(steps), -1, f).mean(dim=-1)

        return ((speeds(generated) + 1e-4).log() - (speeds(real) + 1e-4).log()).abs().mean()

    def _contact(self, prior, future, seeds, fresh, fake, real_control, control) -> torch.Tensor:
        """``loss.contact``'s term: how much faster than in real motion the ankles slide while
        near the ground (within CONTACT_HEIGHT of the seed's lowest ankle in both frames of a
        step), in centimetres per frame, as max(0, generated - real) per rollout: a real walk's
        stance foot moves in the body frame, an arm action's stands. A rollout from a real seed
        is held to the real window that followed it; with ``loss.contact_seeds = "all"`` a
        rollout from a replayed seed is held to the mean of the batch's real windows of its
        control (none there: it is left out). 0 when no rollout is judged. With ``loss.contact_by``
        each rollout's excess is weighed by its label's weight over ``loss.contact``."""

        def sliding(seed, frames):  # normalised (B, P, C), (B, T, C) -> (B,) mean horizontal ankle step in contact
            ground = self._ground(seed)
            feet = self._metres(torch.cat([seed[:, -1:], frames], 1))[:, :, self.ankles]  # the seam's step first
            low = feet[..., 2] - ground[:, None, None] < CONTACT_HEIGHT
            contact = (low[:, 1:] & low[:, :-1]).to(feet.dtype)
            steps = _length(feet[:, 1:, :, :2] - feet[:, :-1, :, :2])
            return 100.0 * (contact * steps).mean(dim=(1, 2))

        everywhere = self.config.loss.contact_seeds == "all"
        if everywhere:
            same = (control[:, None] == real_control[None]).all(dim=-1).to(fake.dtype)  # (B, B) rollout x real window
            judged = fresh | (same.sum(dim=1) > 0)
        else:
            judged = fresh
        if not judged.any():
            return fake.new_zeros(())
        real = future[:, : fake.shape[1]]
        if everywhere:
            slid = sliding(prior, real)
            reference = torch.where(fresh, slid, (same @ slid) / same.sum(dim=1).clamp_min(1.0))[judged]
        else:  # only the judged rows' ankles: the term runs in every generator step of the preset
            reference = sliding(prior[judged], real[judged])
        excess = (sliding(seeds[judged], fake[judged]) - reference).clamp_min(0)
        return (excess * self._contact_share(control[judged]).to(excess.dtype)).mean()

    def _ground(self, seed: torch.Tensor) -> torch.Tensor:
        """(B,) metres: each normalised (B, P, C) seed's lowest ankle height, the ground its
        rollout's feet and wrists are measured against (as the scoreboard's ``seed_ground``)."""
        return self._metres(seed)[:, :, self.ankles, 2].amin(dim=(1, 2))

    def _contact_share(self, control: torch.Tensor) -> torch.Tensor:
        """(B,) each rollout's contact weight over ``loss.contact``: its label's weight from
        ``loss.contact_by`` (the largest, where several of its labels have one), else 1."""
        if not len(self.contact_weights):
            return control.new_ones(len(control))
        named = (control > 0) & (self.contact_weights >= 0)
        own = torch.where(named, self.contact_weights, torch.full_like(control, -1.0)).amax(dim=1)
        return (
            torch.where(named.any(dim=1), own, torch.full_like(own, self.config.loss.contact))
            / self.config.loss.contact
        )

    def _posture(self, prior, future, seeds, fresh, fake, control, real_control) -> torch.Tensor:
        """``loss.posture``'s term: for each control of the batch's rollouts from replayed seeds,
        the share of their frames that bend (the lower wrist within the scoreboard's
        ``BEND_HEIGHT`` of the seed's lowest ankle, softened over 5 cm) against the same share
        over the batch's real windows of that control, as the absolute difference, averaged over
        the controls. A rollout from a replayed seed stands for motion that has run for several
        chunks, where a 30 s lift comes to bend twice as often as real lifts do (and slides its
        feet as bending feet do: benchmarks/bench_long_postures.py). A control none of the real
        windows has is left out; 0 when no rollout is judged."""

        def bent(seed, frames):  # normalised (B, P, C), (B, T, C) -> (B, T) soft: the lower wrist near the ground
            ground = self._ground(seed)
            wrist = self._metres(frames)[:, :, self.wrists, 2].amin(dim=2)
            return torch.sigmoid((BEND_HEIGHT - (wrist - ground[:, None])) / 0.05)

        replayed = ~fresh
        if not replayed.any():
            return fake.new_zeros(())
        generated = bent(seeds[replayed], fake[replayed]).mean(dim=1)
        real = bent(prior, future[:, : fake.shape[1]]).mean(dim=1)

        def gap(mine, theirs):
            return (generated[mine].mean() - real[theirs].mean()).abs()

        return self._per_control(control[replayed], real_control, gap, fake.new_zeros(()))

    def _spectrum(self, fake, future, control, real_control) -> torch.Tensor:
        """``loss.spectrum``'s term: for each control of the batch's rollouts, the scoreboard's
        NPSS between the power spectrum of its rollouts, in metres, and that of the batch's real
        windows of that control, averaged over the controls. Rollouts from replayed seeds count
        too: they stand for motion that has run for several chunks, where a 30 s rollout's
        spectrum drifts. A control none of the real windows has is left out; 0 when none is left."""
        generated = self._metres(fake).flatten(2)
        real = self._metres(future[:, : fake.shape[1]]).flatten(2)

        def distance(mine, theirs):
            return losses.spectrum_distance(losses.power_spectrum(generated[mine]), losses.power_spectrum(real[theirs]))

        return self._per_control(control, real_control, distance, fake.new_zeros(()))

    def _phase(self, seeds: torch.Tensor, fake: torch.Tensor, control: torch.Tensor) -> torch.Tensor:
        """``loss.phase``'s term: for each control of the batch's rollouts (all seeds), the mean
        speed at each of the chunk's frames, over its rollouts' chunks and the joint angles (or,
        with ``loss.phase_of = "position"``, the joints' positions; the first frame's step is the
        one across the seam), and the mean square of its log over its mean across the frames,
        averaged over the controls. Real motion has no seams, so its speed is the same at every
        frame of a window (benchmarks/bench_chunk_phase.py: within 9 % of its median), while a
        generator left alone slows at every seam and rushes in the chunk's middle; the term asks
        only the batch's average at each frame to be flat, not any one rollout. With
        ``loss.phase_on``, only the controls with one of its labels on (``loss.phase_channels``,
        filled from the data) are judged; 0 when the batch has none."""
        f = self.config.model.future
        positions = self._metres(torch.cat([seeds[:, -1:], fake], 1))  # the seam's step first
        if self.config.loss.phase_of == "angle":
            u = positions[:, :, self.angles[:, 0]] - positions[:, :, self.angles[:, 1]]
            v = positions[:, :, self.angles[:, 2]] - positions[:, :, self.angles[:, 1]]
            sine = _length(torch.linalg.cross(u, v))
            angles = torch.atan2(sine, (u * v).sum(dim=-1))  # (B, 1 + T, A) radians, smooth near 0 and pi
            steps = angles.diff(dim=1).abs().mean(dim=-1)
        else:
            steps = _length(positions.diff(dim=1)).mean(dim=-1)  # (B, chunks x f)
        by_phase = steps.view(len(steps), -1, f).mean(dim=1)  # (B, f)
        distances = []
        for key in control.unique(dim=0):
            if self.config.loss.phase_on and not (key[self.phase_channels] > 0).any():
                continue
            profile = by_phase[(control == key).all(dim=1)].mean(dim=0) + 1e-4
            distances.append((profile.log() - profile.mean().log()).square().mean())
        return torch.stack(distances).mean() if distances else by_phase.new_zeros(())

    def _coverage(self, classifier, chunks, labels, future, real_control) -> torch.Tensor:
        """``loss.coverage``'s term: for each control of the batch's rollouts, the MMD between
        the control classifier's features of its generated chunks (rollouts from replayed seeds
        too) and those of the batch's real chunks of that control, averaged over the controls.
        The classification term asks every chunk to be recognisable; this one asks a control's
        chunks to spread over the real ones, the ambiguous real clips included. A control with
        fewer than two real chunks in the batch is left out; 0 when none is left."""
        features = classifier.embed(chunks)
        real_chunks, real_labels = self._chunks(future, real_control)
        with torch.no_grad():
            theirs = classifier.embed(real_chunks)

        def distance(mine, real):
            return losses.mmd(features[mine], theirs[real])

        return self._per_control(labels, real_labels, distance, features.new_zeros(()), least=2)

    @staticmethod
    def _per_control(control, real_control, distance, none: torch.Tensor, least: int = 1) -> torch.Tensor:
        """The mean over the controls of the (B, Y) ``control`` of ``distance(mine, theirs)``, the
        masks of the rows with that control and of the ``real_control`` rows with it; a control
        with fewer than ``least`` real rows is left out, and ``none`` is returned when none is left."""
        distances = []
        for key in control.unique(dim=0):
            mine, theirs = (control == key).all(dim=1), (real_control == key).all(dim=1)
            if theirs.sum() >= least:
                distances.append(distance(mine, theirs))
        return torch.stack(distances).mean() if distances else none

    def _real_beliefs(self, classifier, prior, future, fresh, control, shift=None) -> torch.Tensor:
        """``loss.classification_target = "real"``: the classification term's target for each
        chunk of a rollout from a real seed is the control classifier's belief on the real
        window's chunk at the same place, so a generated chunk is asked to be as recognisable
        as the real motion that followed its seed, no more (a still stretch of a lift is
        ambiguous in the real data too); chunks of replayed seeds keep their one-hot label. With
        ``shift`` (``_shifts``), the real windows are shifted as the generated ones are."""
        fresh = fresh.repeat_interleave(self.config.train.rollout_chunks)
        real_chunks, labels = self._windows(prior, future, control, shift)
        with torch.no_grad():
            believed = losses.beliefs(classifier(real_chunks), self.fields)
        return torch.where(fresh[:, None], believed, labels)

    def _scoped(self, per_chunk: torch.Tensor) -> torch.Tensor:
        """(B x chunks, Y) values of a rollout's chunks, as the classification term reads them:
        unchanged, or (``loss.classification_over = "rollout"``) averaged over each rollout's
        chunks, so that one rollout is judged as a whole and a still chunk of a throw costs
        nothing while the rollout as a whole is recognisably a throw."""
        if self.config.loss.classification_over == "chunk":
            return per_chunk
        return per_chunk.view(-1, self.config.train.rollout_chunks, per_chunk.shape[-1]).mean(dim=1)

    def classifier_step(self, iteration: int, norms: bool) -> dict:
        _, future, control = self._real()
        chunks, labels = self._chunks(future, control)
        return self._classifier_update(chunks, labels, iteration, norms)

    def generator_step(self, iteration: int, norms: bool) -> dict:
        w, t = self.config.loss, self.config.train
        classifier, twin = self.networks["classifier"], self.networks.get("twin")
        judges = [self.networks[name] for name in ("critic", "replay_critic") if name in self.networks]
        frozen = [n for n in (*judges, classifier, twin) if n is not None]
        for network in frozen:
            _frozen(network, True)
        generator = self.networks["generator"]
        ramped = bool(generator.config.seam_ramp)
        totals: dict[str, float] = defaultdict(float)
        try:
            for g in range(t.n_generator):
                prior, future, real_control = self._real()
                seeds, control, depth = self._seeds(prior, real_control, iteration)
                if w.diversity:
                    prior, future, seeds, control, real_control, depth = self._paired(
                        prior, future, seeds, control, real_control, depth
                    )
                fresh = depth == 0  # the rollouts from real seeds
                generator.unramped_first = [] if ramped else None  # each chunk's own first frame
                keep = self._keep()
                noise = self._noises(len(seeds), keep)
                if w.reconstruction:
                    noise, encoded, posterior = self._encoded(prior, future, fresh, control, noise, keep)
                    if generator.config.learned_prior:
                        generator.given_codes, generator.recorded_priors = encoded, []
                fake = self._rollout(self.wrapped["rollout"], seeds, control, noise, keep)
                if w.reconstruction:
                    kl = self._kl(posterior, encoded, generator.recorded_priors)
                    generator.given_codes, generator.recorded_priors = None, None
                unramped = generator.unramped_first or ()
                shift = self._shifts(len(fake))
                chunks, labels = self._windows(seeds, fake, control, shift)
                if w.classification_target == "real":
                    target = self._real_beliefs(classifier, prior, future, fresh, control, shift)
                    judged = losses.soft_classification_loss
                else:
                    target, judged = labels, losses.classification_loss
                classification = judged(self._scoped(classifier(chunks)), self._scoped(target), self.fields)
                terms = {
                    "adversarial": self._adversarial(fresh, seeds, fake, control),
                    "blend": self._blend(seeds, fake, unramped, keep),
                    "classification": classification,
                }
                weights = {"adversarial": 1.0, "blend": w.blend, "classification": w.classification}
                if w.speed:
                    terms["speed"] = self._speed(self._after_real_seeds(prior, future, fresh, fake), fake)
                    weights["speed"] = w.speed
                if w.contact:
                    terms["contact"] = self._contact(prior, future, seeds, fresh, fake, real_control, control)
                    weights["contact"] = w.contact
                if w.posture:
                    terms["posture"] = self._posture(prior, future, seeds, fresh, fake, control, real_control)
                    weights["posture"] = w.posture
                if w.spectrum:
                    terms["spectrum"] = self._spectrum(fake, future, control, real_control)
                    weights["spectrum"] = w.spectrum
                if w.phase:
                    terms["phase"] = self._phase(seeds, fake, control)
                    weights["phase"] = w.phase
                if w.coverage:
                    terms["coverage"] = self._coverage(classifier, chunks, labels, future, real_control)
                    weights["coverage"] = w.coverage
                if w.twin:
                    terms["twin"] = -losses.classification_loss(twin(chunks), labels, self.fields)
                    weights["twin"] = w.twin
                if w.diversity:
                    h = len(fake) // 2
                    terms["diversity"] = losses.diversity_loss(
                        fake[:h], fake[h : 2 * h], noise[:h], noise[h : 2 * h], w.diversity_bound
                    )
                    weights["diversity"] = w.diversity
                if w.reconstruction:
                    terms.update(self._reconstruction(fake, future, encoded, kl))
                    weights.update(reconstruction=w.reconstruction, kl=w.reconstruction * w.reconstruction_kl)
                loss = sum(weights[k] * _finite(v, f"generator {k}", iteration) for k, v in terms.items())
                learning = ["generator"] + (["posterior"] if w.reconstruction else [])
                for name in learning:
                    self.optimisers[name].zero_grad(set_to_none=True)
                loss.backward()
                if norms:
                    totals["grad_norm/generator"] += _gradient_norm(self.networks["generator"]) / t.n_generator
                for name in learning:
                    self.optimisers[name].step()
                self._update_average(average_updates(iteration, t.n_generator, g))
                self._remember(fake, control, depth)
                for k, v in terms.items():
                    totals[f"generator/{k}"] += float(v.detach()) / t.n_generator
                totals["generator/loss"] += float(loss.detach()) / t.n_generator
                totals["generator/seed_depth"] += float(depth.float().mean()) / t.n_generator  # 0: real
        finally:
            generator.unramped_first = generator.given_codes = generator.recorded_priors = None
            for network in frozen:
                _frozen(network, False)
        return dict(totals)

    def state_dict(self) -> dict:
        state = super().state_dict()
        state["replay"] = {"seeds": self.replay_seeds, "controls": self.replay_controls, "depths": self.replay_depths}
        return state

    def load_state_dict(self, state: dict) -> None:
        super().load_state_dict(state)
        replay = state.get("replay", {})
        seeds, controls = replay.get("seeds"), replay.get("controls")
        device = self.context.device
        self.replay_seeds = None if seeds is None else seeds.to(device)
        self.replay_controls = None if controls is None else controls.to(device)
        depths = replay.get("depths")  # a checkpoint from before train.replay_depth: one rollout deep
        if depths is None and seeds is not None:
            depths = torch.ones(len(seeds), dtype=torch.long)
        self.replay_depths = None if depths is None else depths.to(device)
