"""The paper's loss terms as plain functions (equation numbers of seed-paper.txt).

Shapes: motions (B, T, C) with C = 3J; positions for the skeleton loss (B, T, J, 3) metres.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping, Sequence

import torch
import torch.nn.functional as F

from motionsynth.core.errors import check_shape


def critic_loss(
    real_scores: torch.Tensor, fake_scores: torch.Tensor, penalty: torch.Tensor, weight: float
) -> torch.Tensor:
    """Eq. 6 with the standard WGAN-GP sign (docs/deviations.md): E[D(f)] - E[D(r)] + lambda * L_gp."""
    return fake_scores.mean() - real_scores.mean() + weight * penalty


def interpolate(real: torch.Tensor, fake: torch.Tensor, epsilon: torch.Tensor) -> torch.Tensor:
    """Alg. 1 line 7 as corrected (a typo in the paper; docs/deviations.md): m_hat = eps * r + (1 - eps) * f, one eps per sample."""
    check_shape("epsilon", epsilon, (real.shape[0],))
    e = epsilon.view(-1, *([1] * (real.dim() - 1)))
    return e * real + (1 - e) * fake


def gradient_penalty(critic: Callable[[torch.Tensor], torch.Tensor], interpolated: torch.Tensor) -> torch.Tensor:
    """Eq. 7: E[(||grad_m_hat D(m_hat)||_2 - 1)^2], differentiable (create_graph) for the critic step."""
    interpolated = interpolated.detach().requires_grad_(True)
    return penalty_from_scores(critic(interpolated), interpolated)


def penalty_from_scores(scores: torch.Tensor, interpolated: torch.Tensor) -> torch.Tensor:
    """Eq. 7 from scores the critic already gave ``interpolated`` (which must require grad)."""
    (gradient,) = torch.autograd.grad(scores.sum(), interpolated, create_graph=True)
    return ((gradient.flatten(1).norm(2, dim=1) - 1.0) ** 2).mean()


def generator_adversarial_loss(fake_scores: torch.Tensor) -> torch.Tensor:
    """First term of Eq. 8: -E[D(f)]."""
    return -fake_scores.mean()


def bone_vectors(positions: torch.Tensor, bones: Sequence[tuple[int, int]]) -> torch.Tensor:
    """(..., J, 3) -> (..., S, 3): child minus parent for each bone s = (i, j)."""
    parents = torch.tensor([a for a, _ in bones], device=positions.device)
    children = torch.tensor([b for _, b in bones], device=positions.device)
    return positions[..., children, :] - positions[..., parents, :]


def skeleton_loss(
    reference: torch.Tensor, future: torch.Tensor, bones: Sequence[tuple[int, int]], form: str = "length"
) -> torch.Tensor:
    """Eq. 9: (1/T) sum_s sum_t of the bone difference between reference frame x_0 and z_t.

    Args:
        reference: (B, J, 3) the first frame of the real seed, metres.
        future: (B, T, J, 3) generated frames, metres.
        form: ``"length"`` compares bone lengths |len(x_0^s) - len(z_t^s)| (the text's stated
            purpose, our default, docs/deviations.md); ``"relative"`` divides each bone's
            difference by its reference length, so short bones count as much as long ones;
            ``"vector"`` is Eq. 9 literally, ||x_0^s - z_t^s||, which also penalises every limb
            rotation.
    Returns:
        scalar, averaged over the batch.
    """
    check_shape("skeleton reference", reference, (future.shape[0], future.shape[2], 3))
    ref = bone_vectors(reference, bones)[:, None]  # (B, 1, S, 3)
    gen = bone_vectors(future, bones)  # (B, T, S, 3)
    if form == "length":
        difference = (ref.norm(dim=-1) - gen.norm(dim=-1)).abs()
    elif form == "relative":
        difference = (ref.norm(dim=-1) - gen.norm(dim=-1)).abs() / ref.norm(dim=-1).clamp_min(1e-6)
    elif form == "vector":
        difference = (ref - gen).norm(dim=-1)
    else:
        raise ValueError(f"unknown skeleton loss form {form!r}; valid: length, relative, vector")
    return difference.sum(dim=-1).mean()


def blend_loss(prior: torch.Tensor, future: torch.Tensor, form: str = "position") -> torch.Tensor:
    """Eq. 10: E[||x_T - z_0||^2], the last prior frame against the first generated frame.

    ``form="velocity"`` compares z_0 with the seed's constant-velocity step x_T + (x_T - x_{T-1})
    instead, so a moving body is not asked to stop for a frame at every seam."""
    target = prior[:, -1]
    if form == "velocity":
        target = 2 * prior[:, -1] - prior[:, -2]
    elif form != "position":
        raise ValueError(f"unknown blend loss form {form!r}; valid: position, velocity")
    return (target - future[:, 0]).pow(2).sum(dim=-1).mean()


def diversity_loss(
    first: torch.Tensor, second: torch.Tensor, noise_first: torch.Tensor, noise_second: torch.Tensor, bound: float
) -> torch.Tensor:
    """The diversity-sensitive term of DSGAN (Yang et al., ICLR 2019), as a loss to minimise:
    minus the mean over pairs of min(d(x1, x2) / d(z1, z2), bound), with d the mean absolute
    difference per pair. Each pair is two outputs of one condition (here: one seed and label)
    from other noise, so a generator that ignores its noise pays ``bound`` per pair."""
    check_shape("second", second, tuple(first.shape))
    check_shape("noise_second", noise_second, tuple(noise_first.shape))
    outputs = (first - second).abs().flatten(1).mean(dim=1)
    noises = (noise_first - noise_second).abs().flatten(1).mean(dim=1).clamp_min(1e-6)
    return -(outputs / noises).clamp(max=bound).mean()


def power_spectrum(clips: torch.Tensor) -> torch.Tensor:
    """(N, T, D) -> (F, D): the mean power over clips of each dimension, its mean removed
    (evaluation/quality.py's ``power_spectrum``, differentiably)."""
    x = clips - clips.mean(dim=1, keepdim=True)
    return torch.fft.rfft(x, dim=1).abs().square().mean(dim=0)


def spectrum_distance(generated: torch.Tensor, real: torch.Tensor) -> torch.Tensor:
    """The scoreboard's NPSS (LaFAN1's power-spectrum distance, evaluation/quality.py ``npss``)
    between power spectra (F, D) as ``power_spectrum`` gives them: per dimension the earth
    mover's distance between the normalised cumulative spectra, weighted by the real power."""
    check_shape("generated", generated, tuple(real.shape))
    g = generated / generated.sum(dim=0, keepdim=True).clamp_min(1e-12)
    r = real / real.sum(dim=0, keepdim=True).clamp_min(1e-12)
    emd = (g.cumsum(dim=0) - r.cumsum(dim=0)).abs().sum(dim=0)
    return (emd * real.sum(dim=0) / real.sum().clamp_min(1e-12)).sum()


def mmd(generated: torch.Tensor, real: torch.Tensor, scales: Sequence[float] = (0.5, 1.0, 2.0)) -> torch.Tensor:
    """The squared maximum mean discrepancy (Gretton et al., JMLR 2012; the biased estimate,
    never negative) between two sets of feature vectors (N, D) and (M, D), with a sum of
    Gaussian kernels whose bandwidths are ``scales`` times the median distance between the
    real vectors (held fixed: no gradient flows into the bandwidth). 0 when the sets match
    in distribution, up to 2 x len(scales) when they are far apart."""
    check_shape("real", real, (None, generated.shape[1]))
    with torch.no_grad():
        distances = torch.cdist(real, real)
        off = distances[~torch.eye(len(real), dtype=torch.bool, device=real.device)]
        median = off.median().clamp_min(1e-6) if off.numel() else distances.new_ones(())
    pairs = [torch.cdist(a, b).square() for a, b in ((generated, generated), (real, real), (generated, real))]
    total = generated.new_zeros(())
    for scale in scales:
        width = 2.0 * (scale * median) ** 2
        gg, rr, gr = (torch.exp(-d / width).mean() for d in pairs)
        total = total + gg + rr - 2.0 * gr
    return total


def classification_loss(logits: torch.Tensor, control: torch.Tensor, fields: Mapping[str, slice]) -> torch.Tensor:
    """Eq. 11: cross-entropy of the control label, summed over the control vector's fields."""
    check_shape("logits", logits, tuple(control.shape))
    return sum(F.cross_entropy(logits[:, block], control[:, block].argmax(dim=-1)) for block in fields.values())


def soft_classification_loss(logits: torch.Tensor, target: torch.Tensor, fields: Mapping[str, slice]) -> torch.Tensor:
    """Eq. 11 against a probability distribution per field instead of a one-hot label (the
    rollout trainer's ``loss.classification_target = "real"``), summed over the fields."""
    check_shape("logits", logits, tuple(target.shape))
    return sum(F.cross_entropy(logits[:, block], target[:, block]) for block in fields.values())


def beliefs(logits: torch.Tensor, fields: Mapping[str, slice]) -> torch.Tensor:
    """The classifier's probabilities per field, laid out as the control vector."""
    out = torch.zeros_like(logits)
    for block in fields.values():
        out[:, block] = logits[:, block].softmax(dim=-1)
    return out


def classification_accuracy(logits: torch.Tensor, control: torch.Tensor, fields: Mapping[str, slice]) -> float:
    """Fraction of samples whose every field is predicted right."""
    right = torch.ones(logits.shape[0], dtype=torch.bool, device=logits.device)
    for block in fields.values():
        right &= logits[:, block].argmax(-1) == control[:, block].argmax(-1)
    return float(right.float().mean())
