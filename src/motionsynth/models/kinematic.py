"""Skeleton-exact networks of the improved model: a generator that emits bone directions and a
root offset, positions rebuilt along the kinematic tree with the seed's bone lengths (so no
bone can stretch, however long the rollout), and a fully convolutional critic that scores a
whole sequence of any length, with velocity and acceleration channels, at two time scales.

Both keep the interface of the paper's networks: normalised positions (B, T, C) in and out.
The generator holds the data's normaliser as buffers (saved in its state dict) to move
between normalised and metric space.
"""

from __future__ import annotations

import torch
from torch import nn

from motionsynth.core.errors import check_shape
from motionsynth.core.skeleton import get_skeleton
from motionsynth.models.attention import SelfAttention1d
from motionsynth.models.blocks import conv_block
from motionsynth.models.config import ModelConfig
from motionsynth.models.generator import AttentionGenerator


def tree_order(parents: tuple[int, ...], root: int) -> list[tuple[int, int, int, float]]:
    """Walk the skeleton's bones outward from ``root`` (any joint), treating them as undirected.

    Returns (known joint, new joint, bone index, sign) in an order where each known joint is
    placed before it is used: ``new = known + sign * length[bone] * direction[bone]``, with
    directions pointing from a bone's parent to its child (sign -1 walks a bone upwards).
    """
    bones = [(p, j) for j, p in enumerate(parents) if p >= 0]
    order, placed, frontier = [], {root}, [root]
    while frontier:
        joint = frontier.pop(0)
        for index, (parent, child) in enumerate(bones):
            if parent == joint and child not in placed:
                order.append((joint, child, index, 1.0))
                placed.add(child)
                frontier.append(child)
            elif child == joint and parent not in placed:
                order.append((joint, parent, index, -1.0))
                placed.add(parent)
                frontier.append(parent)
    return order


class KinematicGenerator(AttentionGenerator):
    """The paper's encoder / bottleneck / attention decoder with a kinematic output layer.

    For each future frame the decoder emits, per bone, an offset added to that bone's unit
    direction in the last seed frame (then renormalised), and an offset of the root joint
    (the pelvis) in normalised units. With ``kinematic_output="velocity"`` the outputs are
    instead changes to the seed's last frame-to-frame velocity, summed over the frames, so
    motion continues smoothly through the seam; ``smoothing`` (frames) low-passes the outputs
    with a fixed Gaussian (``control_smoothing``, filled from ``smoothing_by``, gives samples of
    some labels a Gaussian of their own); ``step_bound`` bounds each output softly (tanh), so that no frame's
    direction can ignore the seed's, after the low-pass or, with ``bound_first``, before it (a
    Gaussian average of bounded values keeps the bound, and no saturating output can sharpen a
    turn past what the low-pass lets through). ``seam_ramp`` (frames) makes the seam exact: the
    outputs are shifted so that the first frame continues each bone's direction (and the root)
    at the seed's last frame-to-frame velocity, the shift fading out (half a cosine) over that
    many frames, so a chunk cannot start with a jump whatever the decoder emits (while
    ``unramped_first`` is a list, each call appends the first frame the decoder would have
    produced without the shift, which the trainer's blend term judges instead). ``detail``
    adds a second head after the low-pass: from the decoder's features and ``detail`` channels
    of fresh noise per frame, a change of each bone direction of at most ``detail_bound`` (and
    of the root, times the mean bone length), so the fine, frame-to-frame texture of recorded
    markers can be learned without the smooth motion jittering. Positions follow by forward
    kinematics with each sample's mean bone lengths over its seed, so every generated bone
    keeps its seed length exactly. ``prefix_noise`` and ``prefix_dropout`` corrupt, in training
    only, what the encoder sees of the seed (frames replaced by the mean pose; Gaussian noise):
    the pose the output is built from, and the bone lengths, stay the
    seed's own, so the motion still starts exactly where the seed ends. ``context`` lets the
    encoder read earlier frames of a rollout too (the base class's ``encode``); the output is
    still built from the last ``prior`` frames. ``learned_prior`` draws the bottleneck noise from a
    Gaussian read from the seed (``_drawn``) instead of the standard normal.
    ``set_normaliser`` must be called before training (the trainer does it).
    """

    def __init__(self, config: ModelConfig) -> None:
        super().__init__(config)
        skeleton = get_skeleton(config.skeleton)
        joints = skeleton.num_joints
        if config.channels != 3 * joints:
            raise ValueError(f"skeleton {skeleton.name} has {joints} joints, so channels must be {3 * joints}")
        self.bones = skeleton.bones
        root = skeleton.index("pelvis") if "pelvis" in skeleton.joint_names else skeleton.parents.index(-1)
        self.root = root
        self.order = tree_order(skeleton.parents, root)
        h = config.hidden
        self.decoder_out = nn.Sequential(conv_block(h, h), nn.Conv1d(h, 3 * len(self.bones) + 3, 3, padding=1))
        with torch.no_grad():  # start close to holding the last seed pose
            self.decoder_out[-1].weight.mul_(0.01)
            self.decoder_out[-1].bias.zero_()
        if config.detail:  # unsmoothed, bounded detail from per-frame noise (the marker-level texture)
            self.detail_out = nn.Sequential(
                conv_block(h + config.detail, h), nn.Conv1d(h, 3 * len(self.bones) + 3, 3, padding=1), nn.Tanh()
            )
            with torch.no_grad():
                self.detail_out[-2].weight.mul_(0.01)
                self.detail_out[-2].bias.zero_()
        if config.learned_prior:  # the seed's own Gaussian over the bottleneck noise, from a zero start: N(0, I)
            self.prior_head = nn.Sequential(
                nn.Linear(config.latent, h), nn.LeakyReLU(0.2), nn.Linear(h, 2 * config.noise)
            )
            with torch.no_grad():
                self.prior_head[-1].weight.zero_()
                self.prior_head[-1].bias.zero_()
        # while a trainer sets them: (B,) rows whose noise is a code already (the posterior's), and a list that
        # each call appends its prior's (mean, log-variance) to
        self.given_codes: torch.Tensor | None = None
        self.recorded_priors: list[tuple[torch.Tensor, torch.Tensor]] | None = None
        # fixed Gaussians over time on the raw outputs (not learned): model.smoothing's first, then one
        # per other sigma of control_smoothing, mixed per sample by its control vector
        sigmas = [config.smoothing] + sorted({s for s in config.control_smoothing if s >= 0} - {config.smoothing})
        if max(sigmas) > 0:
            half = max(int(3 * s + 0.5) for s in sigmas)
            t = torch.arange(-half, half + 1, dtype=torch.float32)
            kernels = torch.stack(  # each cut at its own 3 sigma, as a single Gaussian is
                [torch.exp(-0.5 * (t / max(s, 1e-6)) ** 2) * (t.abs() <= int(3 * s + 0.5)) for s in sigmas]
            )
            self.register_buffer("smoothing", (kernels / kernels.sum(dim=1, keepdim=True))[:, None])  # (K, 1, L)
        else:
            self.smoothing = None
        mix = torch.zeros(config.control, len(sigmas))  # control channel -> its sigma's kernel
        for channel, s in enumerate(config.control_smoothing):
            if s >= 0:
                mix[channel, sigmas.index(s)] = 1.0
        self.register_buffer("smoothing_mix", mix, persistent=False)
        # the outputs the labels' sigmas apply to: all, or the bones of the trunk, head and arms (not the legs,
        # hips or root) with smoothing_by_body = "upper"
        lower = ("hip", "knee", "ankle", "foot", "toe")
        own = [
            config.smoothing_by_body == "all" or not any(n in skeleton.joint_names[c] for n in lower)
            for _, c in self.bones
        ]
        own = torch.tensor(own + [config.smoothing_by_body == "all"], dtype=torch.float32).repeat_interleave(3)
        self.register_buffer("smoothing_own", own[:, None], persistent=False)  # (3S + 3, 1)
        t = torch.arange(config.future, dtype=torch.float32)  # 1 at the seam, fading to 0 over seam_ramp frames
        ramp = 0.5 * (1 + torch.cos(torch.pi * t / max(config.seam_ramp, 1))) * (t < config.seam_ramp)
        self.register_buffer("ramp", ramp, persistent=False)
        # a list while a trainer records, with seam_ramp, each call's unramped first frame (B, C)
        self.unramped_first: list[torch.Tensor] | None = None
        self.register_buffer("mean", torch.zeros(config.channels))
        self.register_buffer("std", torch.ones(config.channels))
        self.register_buffer("parent_index", torch.tensor([p for p, _ in self.bones]))
        self.register_buffer("child_index", torch.tensor([c for _, c in self.bones]))

    def set_normaliser(self, mean: torch.Tensor, std: torch.Tensor) -> None:
        self.mean.copy_(torch.as_tensor(mean, dtype=self.mean.dtype))
        self.std.copy_(torch.as_tensor(std, dtype=self.std.dtype))

    def metres(self, normalised: torch.Tensor) -> torch.Tensor:
        """(B, T, C) normalised -> (B, T, J, 3) metres."""
        return (normalised * self.std + self.mean).view(*normalised.shape[:2], -1, 3)

    def bone_vectors(self, positions: torch.Tensor) -> torch.Tensor:
        """(B, T, J, 3) -> (B, T, S, 3), child minus parent."""
        return positions[..., self.child_index, :] - positions[..., self.parent_index, :]

    def _bounded(self, steps: torch.Tensor) -> torch.Tensor:
        """The soft bound b tanh(x / b) of ``model.step_bound``, componentwise."""
        return self.config.step_bound * torch.tanh(steps / self.config.step_bound)

    def forward(self, prior: torch.Tensor, control: torch.Tensor, noise: torch.Tensor | None = None) -> torch.Tensor:
        c = self.config
        code = self.encode(self._corrupted(prior) if self.training else prior, control)
        noise = self.noise_input(prior, noise)
        if c.noise:
            code = torch.cat([code, self._drawn(code, noise[:, : c.noise])], dim=-1)
        features = self.attention(self.decoder_in(self.expand(code).view(-1, c.hidden, c.future)))
        raw = self.decoder_out(features)  # (B, 3S + 3, F)
        bones = len(self.bones)
        if c.step_bound and c.bound_first:  # bound, then low-pass: the bound cannot sharpen a turn
            raw = torch.cat([self._bounded(raw[:, : 3 * bones]), raw[:, 3 * bones :]], dim=1)
        if self.smoothing is not None:
            raw = self._low_pass(raw, control)
        raw = raw.transpose(1, 2)  # (B, F, 3S + 3)
        seed = self.metres(prior[:, -c.prior :])  # (B, P, J, 3): the seed itself, without the context
        vectors = self.bone_vectors(seed)  # (B, P, S, 3)
        lengths = vectors.norm(dim=-1).mean(dim=1)  # (B, S): the seed's mean bone lengths
        units = vectors[:, -2:] / vectors[:, -2:].norm(dim=-1, keepdim=True).clamp_min(1e-6)  # (B, 2, S, 3)
        last = units[:, -1]
        steps = raw[..., : 3 * bones].reshape(*raw.shape[:2], bones, 3)
        if c.step_bound and not c.bound_first:  # a soft bound: small outputs pass, none overrides the seed's
            steps = self._bounded(steps)
        root_steps = raw[..., 3 * bones :] * self.std.view(-1, 3)[self.root]
        if c.detail:  # added after the low-pass, at most detail_bound per unit direction
            per_frame = noise[:, c.noise :].view(len(prior), c.detail, c.future)
            detail = c.detail_bound * self.detail_out(torch.cat([features, per_frame], dim=1)).transpose(1, 2)
            steps = steps + detail[..., : 3 * bones].reshape(steps.shape)
            root_steps = root_steps + detail[..., 3 * bones :] * lengths.mean(dim=1)[:, None, None]
        turn, root_velocity = units[:, -1] - units[:, -2], seed[:, -1, self.root] - seed[:, -2, self.root]
        origin = seed[:, -1:, self.root]
        if c.kinematic_output == "velocity":  # the outputs change the seed's last velocity, integrated
            steps = torch.cumsum(steps + turn[:, None], dim=1)
            root_steps = torch.cumsum(root_steps + root_velocity[:, None], dim=1)
        elif c.seam_ramp:  # the first frame continues the seed at its last velocity; the shift fades out
            if self.unramped_first is not None:  # what the decoder itself put at the seam (for the blend term)
                first = self._positions(origin + root_steps[:, :1], last[:, None] + steps[:, :1], lengths)
                self.unramped_first.append(first[:, 0].to(prior.dtype))
            steps = steps - self.ramp.view(1, -1, 1, 1) * (steps[:, :1] - turn[:, None])
            root_steps = root_steps - self.ramp.view(1, -1, 1) * (root_steps[:, :1] - root_velocity[:, None])
        return self._positions(origin + root_steps, last[:, None] + steps, lengths).to(prior.dtype)

    def prior_of(self, code: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
        """``learned_prior``: the (B, noise) mean and log-variance of the Gaussian that one call's
        noise is drawn from, read from its seed's (B, latent) code, which the head does not train."""
        mean, log_variance = self.prior_head(code.detach()).chunk(2, dim=-1)
        return mean, log_variance.clamp(-8.0, 4.0)

    def _drawn(self, code: torch.Tensor, noise: torch.Tensor) -> torch.Tensor:
        """The bottleneck noise of one call from its standard normal draw: the draw itself, or
        with ``learned_prior`` moved and scaled to the seed's own Gaussian (a conditional prior,
        as in Action2Motion's and other conditional VAEs of motion), so that the noise a sample
        draws lies where the posterior encoder put the codes of real futures of such seeds. The
        head learns only from the trainer's KL term (detached here: the adversarial loss cannot
        shrink the prior to its one best future); rows of ``given_codes`` keep their noise."""
        if not self.config.learned_prior:
            return noise
        mean, log_variance = self.prior_of(code)
        if self.recorded_priors is not None:
            self.recorded_priors.append((mean, log_variance))
        drawn = mean.detach() + (0.5 * log_variance.detach()).exp() * noise
        return drawn if self.given_codes is None else torch.where(self.given_codes[:, None], noise, drawn)

    def _corrupted(self, prior: torch.Tensor) -> torch.Tensor:
        """The encoder's view of a (B, P, C) seed in training: each frame is replaced by zeros
        (the data's mean pose) with probability ``prefix_dropout``, as MoGlow drops its past
        poses, then Gaussian noise of ``prefix_noise`` standard deviations is added. Drawn on the
        CPU from torch's global generator, which a checkpoint stores, so a resumed run draws the
        same."""
        c = self.config
        view = prior
        if c.prefix_dropout:
            kept = torch.rand(prior.shape[:2]) >= c.prefix_dropout
            view = view * kept.to(prior.device, prior.dtype)[..., None]
        if c.prefix_noise:
            view = view + c.prefix_noise * torch.randn(prior.shape).to(prior.device, prior.dtype)
        return view

    def _low_pass(self, raw: torch.Tensor, control: torch.Tensor) -> torch.Tensor:
        """(B, D, F) outputs through the Gaussian of each sample's labels (``smoothing_by``): the
        average of the kernels its control channels name, ``model.smoothing``'s where none does
        (and, with ``smoothing_by_body = "upper"``, for the legs, hips and root)."""
        pad = self.smoothing.shape[-1] // 2
        padded = nn.functional.pad(raw, (pad, pad), mode="replicate")
        passes = [
            nn.functional.conv1d(padded, k.expand(raw.shape[1], 1, -1), groups=raw.shape[1]) for k in self.smoothing
        ]
        if len(passes) == 1:
            return passes[0]
        weights = control.to(raw.dtype).clamp_min(0) @ self.smoothing_mix  # (B, K)
        weights[:, 0] += weights.sum(dim=1) <= 0
        weights = weights / weights.sum(dim=1, keepdim=True)
        mixed = sum(w[:, None, None] * p for w, p in zip(weights.T, passes))
        return self.smoothing_own * mixed + (1 - self.smoothing_own) * passes[0]

    def _positions(self, root: torch.Tensor, directions: torch.Tensor, lengths: torch.Tensor) -> torch.Tensor:
        """Root (B, F, 3), unnormalised bone directions (B, F, S, 3) and lengths (B, S) ->
        normalised (B, F, C) positions by forward kinematics along the tree."""
        directions = directions / directions.norm(dim=-1, keepdim=True).clamp_min(1e-6)
        joints: dict[int, torch.Tensor] = {self.root: root}
        for known, new, bone, sign in self.order:
            joints[new] = joints[known] + sign * lengths[:, None, bone, None] * directions[:, :, bone]
        positions = torch.stack([joints[j] for j in range(len(joints))], dim=2)  # (B, F, J, 3)
        return (positions.flatten(2) - self.mean) / self.std


class SequenceCritic(nn.Module):
    """(B, T, C) motion and (B, Y) control -> (B,) score, for any T of at least 8 frames.

    Each frame's pose, its velocity and its acceleration (finite differences, the first frames
    repeated) and the control vector are the input channels; ``model.critic_lags`` adds, for
    each lag L, the pose minus the pose L frames before (the first frame's for the first L
    frames), scaled by 4 / sqrt(L): how far the body has travelled over L frames, shown to the
    critic directly rather than left to its deeper layers (docs/trials/seams-and-smoothing.md,
    "How far a call travels"). Two strided convolutions reach a half-rate and a quarter-rate
    scale; self-attention runs at the quarter rate; each scale has its own 1x1 scoring layer,
    averaged over time, so every seam of a rollout is judged and the score does not depend on
    the length. No batch statistics: the gradient penalty is per sample.
    ``model.critic_projection`` adds, at each scale, the inner product of a learned embedding of
    the control vector with the time-averaged features (the projection discriminator of Miyato
    and Koyama, 2018), so the score says how well the motion fits its label, not only its input.
    ``model.critic_global`` adds a small MLP's score of those time-averaged features and the
    control vector: the local scores are averaged linearly, so without it the critic cannot say
    "this whole sequence is still" apart from "half of it is".
    ``model.critic_spread`` adds a learned linear score of the spread (standard deviation)
    of those time-averaged features over the samples of the batch with the same control vector
    (a per-label minibatch standard deviation, as in ProGAN, Karras et al. 2018): a generator
    that turns every seed of a label into the same kind of motion has less spread than the
    real windows, and one sample cannot show that. ``sets`` keeps batches apart that share one
    forward pass (real and generated in the critic step): samples are compared only with the
    samples of their own set.
    """

    def __init__(self, config: ModelConfig) -> None:
        super().__init__()
        self.config = config
        h = config.critic_hidden
        self.inputs = (3 + len(config.critic_lags)) * config.channels + config.control
        self.first = conv_block(self.inputs, h, kernel=5)
        self.to_half = conv_block(h, 2 * h, kernel=4, stride=2)
        self.to_quarter = conv_block(2 * h, 2 * h, kernel=4, stride=2)
        self.attention = (
            SelfAttention1d(2 * h, config.attention_reduction) if config.critic_attention else nn.Identity()
        )
        self.score_half = nn.Conv1d(2 * h, 1, 3, padding=1)
        self.score_quarter = nn.Conv1d(2 * h, 1, 3, padding=1)
        self.project = nn.Linear(config.control, 4 * h, bias=False) if config.critic_projection else None
        self.spread = nn.Linear(4 * h, 1, bias=False) if config.critic_spread else None
        self.whole = (
            nn.Sequential(nn.Linear(4 * h + config.control, 4 * h), nn.LeakyReLU(0.2), nn.Linear(4 * h, 1))
            if config.critic_global
            else None
        )

    def features(self, motion: torch.Tensor, control: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
        """The half-rate (B, 2h, T/2) and quarter-rate (B, 2h, T/4) features of (B, T, C) motion."""
        check_shape("critic input", motion, (None, None, self.config.channels))
        check_shape("critic control", control, (motion.shape[0], self.config.control))
        frames = torch.cat([self.channels(motion), control[:, :, None].expand(-1, -1, motion.shape[1])], dim=1)
        half = self.to_half(self.first(frames))
        return half, self.attention(self.to_quarter(half))

    def channels(self, motion: torch.Tensor) -> torch.Tensor:
        """(B, T, C) motion -> (B, (3 + lags) C, T): the pose, its velocity, its acceleration
        and its change over each of ``model.critic_lags``."""
        velocity = torch.diff(motion, dim=1, prepend=motion[:, :1])
        acceleration = torch.diff(velocity, dim=1, prepend=velocity[:, :1])
        lagged = [
            4.0 / lag**0.5 * (motion - torch.cat([motion[:, :1].expand(-1, lag, -1), motion], 1)[:, : motion.shape[1]])
            for lag in self.config.critic_lags
        ]
        return torch.cat([motion, 4.0 * velocity, 8.0 * acceleration, *lagged], dim=-1).transpose(1, 2)

    def forward(self, motion: torch.Tensor, control: torch.Tensor, sets: torch.Tensor | None = None) -> torch.Tensor:
        half, quarter = self.features(motion, control)
        score = self.score_half(half).mean(dim=(1, 2)) + self.score_quarter(quarter).mean(dim=(1, 2))
        pooled = torch.cat([half.mean(dim=2), quarter.mean(dim=2)], dim=1)  # (B, 4h)
        if self.project is not None:
            score = score + (self.project(control.to(pooled.dtype)) * pooled).sum(dim=1)
        if self.whole is not None:
            score = score + self.whole(torch.cat([pooled, control.to(pooled.dtype)], dim=1)).squeeze(-1)
        if self.spread is not None:
            score = score + self.spread(label_spread(pooled, control, sets)).squeeze(-1)
        return score


def label_spread(features: torch.Tensor, control: torch.Tensor, sets: torch.Tensor | None = None) -> torch.Tensor:
    """(B, D) features -> (B, D): each feature's standard deviation (unbiased) over the samples
    with the same control vector (and the same ``sets`` entry, if given) as the sample; 0 for a
    sample alone in its group."""
    same = (control[:, None] == control[None]).all(dim=-1)
    if sets is not None:
        same = same & (sets[:, None] == sets[None])
    same = same.to(features.dtype)
    count = same.sum(dim=1, keepdim=True)
    deviations = features - same @ features / count  # a sample's group shares its mean
    variance = same @ deviations.square() / (count - 1).clamp_min(1)
    return ((variance + 1e-8).sqrt() - 1e-4) * (count > 1)  # 0 where the samples agree
