"""One trainer per family: Algorithm 1 (adversarial) and mean squared error (LSTM baseline).

A trainer owns its networks, optimisers, sampler and random generators, performs one
iteration at a time, and can save and restore all of it. It knows nothing of run folders.
"""

from __future__ import annotations

import copy
import time
from collections import defaultdict
from collections.abc import Sequence

import torch
from torch import nn
from torch.nn.parallel import DistributedDataParallel

from motionsynth.core.errors import TrainingError
from motionsynth.models import ControlClassifier, Critic, build_generator
from motionsynth.models.attention import SelfAttention1d
from motionsynth.training import losses
from motionsynth.training.config import Config
from motionsynth.training.distributed import Context
from motionsynth.training.sampler import ShardedSampler, class_weights
from motionsynth.training.source import PairSource


def _gradient_norm(module: nn.Module) -> float:
    squares = [p.grad.detach().pow(2).sum() for p in module.parameters() if p.grad is not None]
    return float(torch.stack(squares).sum().sqrt()) if squares else 0.0


def _finite(value: torch.Tensor, term: str, iteration: int) -> torch.Tensor:
    if not torch.isfinite(value):
        raise TrainingError(
            f"the {term} loss became {float(value.detach())} at iteration {iteration}; stopping (try a lower train.lr)"
        )
    return value


def average_updates(iteration: int, n_generator: int, g: int) -> int:
    """Generator updates so far, this one included: 1, 2, 3, ... for the 0-based ``iteration``
    and its ``g``-th of ``n_generator`` generator steps (the weight average's warm-up count)."""
    return iteration * n_generator + g + 1


def _frozen(module: nn.Module, frozen: bool) -> None:
    for parameter in module.parameters():
        parameter.requires_grad_(not frozen)


class Trainer:
    """What both families share: networks by name, optimisers, sampler, generators, state."""

    kind = ""

    def __init__(self, config: Config, source: PairSource, context: Context) -> None:
        self.config, self.source, self.context = config, source, context
        weights = None  # train.balance = 0: every pair once per epoch, in the data's proportions
        if config.train.balance > 0:
            classes = source.labels[config.data.control[0]][source.pairs[:, 0].cpu().numpy()]
            weights = class_weights(classes, config.train.balance)
        self.sampler = ShardedSampler(
            len(source), config.train.batch_size, seed=config.train.seed, rank=context.rank, world=context.world,
            weights=weights,
        )  # fmt: skip
        self.random = torch.Generator().manual_seed(config.train.seed * 1000 + 17 + context.rank)
        self.networks: dict[str, nn.Module] = {}
        self.optimisers: dict[str, torch.optim.Optimizer] = {}
        self.base_lr: dict[str, float] = {}
        self.wrapped: dict[str, nn.Module] = {}
        self.phase_seconds: dict[str, float] = defaultdict(float)
        self.elapsed = 0.0  # seconds of training so far, over resumes (train.max_seconds)

    def _add(self, name: str, network: nn.Module, lr: float, betas: tuple[float, float]) -> None:
        network.to(self.context.device)
        self.networks[name] = network
        self.optimisers[name] = torch.optim.Adam(network.parameters(), lr=lr, betas=betas)
        self.base_lr[name] = lr
        if self.context.distributed:
            self.wrapped[name] = DistributedDataParallel(network, device_ids=self._device_ids())
        else:
            self.wrapped[name] = network

    def _done(self, iteration: int) -> float:
        """The share of training done at ``iteration`` (0-based): of ``train.iterations`` or of
        ``train.max_seconds`` spent, whichever is further."""
        t = self.config.train
        return max(iteration / t.iterations, self.elapsed / t.max_seconds if t.max_seconds else 0.0)

    def _decay_lr(self, iteration: int) -> None:
        """``train.lr_decay_from``: every optimiser's learning rate falls linearly from its own
        to 0 over the rest of the training from that share on; off at 1."""
        start = self.config.train.lr_decay_from
        if start >= 1.0:
            return
        factor = min(1.0, max(0.0, (1.0 - self._done(iteration)) / (1.0 - start)))
        for name, optimiser in self.optimisers.items():
            for group in optimiser.param_groups:
                group["lr"] = self.base_lr[name] * factor

    def _device_ids(self) -> list[int] | None:
        return [self.context.device.index] if self.context.device.type == "cuda" else None

    def _noise(self, batch: int) -> torch.Tensor | None:
        size = self.config.model.noise_inputs
        if not size:
            return None
        return torch.randn(batch, size, generator=self.random).to(self.context.device)

    def _batch(self) -> tuple[torch.Tensor, torch.Tensor, torch.Tensor]:
        return self.source.batch(self.sampler.next())

    def state_dict(self) -> dict:
        return {
            "networks": {n: m.state_dict() for n, m in self.networks.items()},
            "optimisers": {n: o.state_dict() for n, o in self.optimisers.items()},
            "sampler": self.sampler.state_dict(),
            "random": self.random.get_state(),
            "torch_random": torch.get_rng_state(),
            "elapsed": self.elapsed,
        }

    def load_state_dict(self, state: dict) -> None:
        for name, network in self.networks.items():
            network.load_state_dict(state["networks"][name])
        for name, optimiser in self.optimisers.items():
            optimiser.load_state_dict(state["optimisers"][name])
        self.sampler.load_state_dict(state["sampler"])
        self.random.set_state(state["random"])
        torch.set_rng_state(state["torch_random"])
        self.elapsed = float(state.get("elapsed", 0.0))

    def sampling_generator(self) -> nn.Module:
        """The generator to sample from: the weight average when there is one."""
        return self.networks["generator"]

    def gammas(self) -> dict[str, float]:
        """Each self-attention block's gamma (Eq. 3), by network."""
        out = {}
        for name, network in self.networks.items():
            if name.endswith("_ema"):
                continue
            for module_name, module in network.named_modules():
                if isinstance(module, SelfAttention1d):
                    out[f"gamma/{name}{'.' + module_name if module_name else ''}"] = float(module.gamma.detach())
        return out

    def _timed(self, phase: str, function, *args):
        start = time.perf_counter()
        result = function(*args)
        self.phase_seconds[phase] += time.perf_counter() - start
        return result


class AdversarialTrainer(Trainer):
    """Algorithm 1: n_critic x (critic step, classifier step on real data), then n_generator
    autoregressive generator steps. Each network is updated only in its own step."""

    kind = "adversarial"
    critic_class: type[nn.Module] = Critic

    def __init__(
        self,
        config: Config,
        source: PairSource,
        context: Context,
        *,
        bones: Sequence[tuple[int, int]],
        mean: torch.Tensor,
        std: torch.Tensor,
        fields: dict[str, slice],
    ) -> None:
        super().__init__(config, source, context)
        t = config.train
        betas = (t.beta1, t.beta2)
        self._add("generator", build_generator(config.model), t.lr, betas)
        self._add("critic", self.critic_class(config.model), t.critics_lr, betas)
        self._add("classifier", ControlClassifier(config.model), t.lr, betas)
        if t.ema:
            self.average = copy.deepcopy(self.networks["generator"]).requires_grad_(False)
            self.networks["generator_ema"] = self.average
        self.bones = list(bones)
        self.mean, self.std = mean.to(context.device), std.to(context.device)
        self.fields = fields
        for name in ("generator", "generator_ema"):  # the kinematic generator works in metres inside
            if hasattr(self.networks.get(name), "set_normaliser"):
                self.networks[name].set_normaliser(self.mean, self.std)

    def _metres(self, normalised: torch.Tensor) -> torch.Tensor:
        """(B, T, C) normalised -> (B, T, J, 3) metres, differentiably."""
        return (normalised * self.std + self.mean).view(*normalised.shape[:2], -1, 3)

    def _normalised(self, metres: torch.Tensor) -> torch.Tensor:
        """(B, T, J, 3) metres -> (B, T, C) normalised: ``_metres``' inverse."""
        return (metres.flatten(2) - self.mean) / self.std

    def critic_step(self, iteration: int, norms: bool) -> dict:
        """Alg. 1 lines 4-13. Real and fake motions are scored in one pass; the interpolates
        in a second pass through the unwrapped critic, so the double backward of the penalty
        covers only them (2x faster on CPU than one pass over all three)."""
        prior, future, control = self._batch()
        with torch.no_grad():
            fake = self.networks["generator"](prior, control, self._noise(len(prior)))
        real, generated = torch.cat([prior, future], 1), torch.cat([prior, fake], 1)
        mixed = losses.interpolate(real, generated, torch.rand(len(prior), generator=self.random).to(prior.device))
        real_scores, fake_scores = self.wrapped["critic"](torch.cat([real, generated])).split(len(prior))
        penalty = _finite(losses.gradient_penalty(self.networks["critic"], mixed), "gradient penalty", iteration)
        return self._critic_update(real_scores, fake_scores, penalty, iteration, norms)

    def _critic_update(self, real_scores, fake_scores, penalty, iteration: int, norms: bool, name="critic") -> dict:
        """Eq. 6 from the scores and penalty of critic ``name``, one Adam step; the logged values."""
        loss = _finite(
            losses.critic_loss(real_scores, fake_scores, penalty, self.config.loss.gradient_penalty),
            name,
            iteration,
        )
        self.optimisers[name].zero_grad(set_to_none=True)
        loss.backward()
        out = {
            f"{name}/loss": float(loss.detach()),
            f"{name}/gradient_penalty": float(penalty.detach()),
            f"{name}/wasserstein": float((real_scores.mean() - fake_scores.mean()).detach()),
        }
        if norms:
            out[f"grad_norm/{name}"] = _gradient_norm(self.networks[name])
        self.optimisers[name].step()
        return out

    def classifier_step(self, iteration: int, norms: bool) -> dict:
        """Alg. 1 lines 14-18: the classifier learns on real futures only."""
        _, future, control = self._batch()
        return self._classifier_update(future, control, iteration, norms)

    def _classifier_update(
        self,
        future: torch.Tensor,
        control: torch.Tensor,
        iteration: int,
        norms: bool,
        name: str = "classifier",
        seen: str = "real",
    ) -> dict:
        """Eq. 11 on futures (B, F, C), one Adam step of network ``name``; the logged values.
        ``seen`` names what it learns on: the control classifier real futures, the rollout
        trainer's twin generated ones."""
        logits = self.wrapped[name](future)
        loss = _finite(losses.classification_loss(logits, control, self.fields), name, iteration)
        self.optimisers[name].zero_grad(set_to_none=True)
        loss.backward()
        out = {
            f"{name}/loss": float(loss.detach()),
            f"{name}/accuracy_{seen}": losses.classification_accuracy(logits.detach(), control, self.fields),
        }
        if norms:
            out[f"grad_norm/{name}"] = _gradient_norm(self.networks[name])
        self.optimisers[name].step()
        return out

    def generator_step(self, iteration: int, norms: bool) -> dict:
        """Alg. 1 lines 20-31: the generator's own output becomes the seed; critic and
        classifier are frozen and used without their distributed wrappers."""
        w = self.config.loss
        prior, _, control = self._batch()
        reference = self._metres(prior[:, :1])[:, 0]  # frame 0 of the real seed (docs/deviations.md)
        with torch.no_grad():
            seed = self.networks["generator"](prior, control, self._noise(len(prior)))
        critic, classifier = self.networks["critic"], self.networks["classifier"]
        _frozen(critic, True)
        _frozen(classifier, True)
        totals: dict[str, float] = defaultdict(float)
        try:
            for g in range(self.config.train.n_generator):
                future = self.wrapped["generator"](seed, control, self._noise(len(prior)))
                terms = {
                    "adversarial": losses.generator_adversarial_loss(critic(torch.cat([seed, future], 1))),
                    "skeleton": losses.skeleton_loss(reference, self._metres(future), self.bones, w.skeleton_form),
                    "blend": losses.blend_loss(seed, future, w.blend_form),
                    "classification": losses.classification_loss(classifier(future), control, self.fields),
                }
                weights = {
                    "adversarial": 1.0,
                    "skeleton": w.skeleton,
                    "blend": w.blend,
                    "classification": w.classification,
                }
                loss = sum(weights[k] * _finite(v, f"generator {k}", iteration) for k, v in terms.items())
                self.optimisers["generator"].zero_grad(set_to_none=True)
                loss.backward()
                if norms:
                    totals["grad_norm/generator"] += (
                        _gradient_norm(self.networks["generator"]) / self.config.train.n_generator
                    )
                self.optimisers["generator"].step()
                self._update_average(average_updates(iteration, self.config.train.n_generator, g))
                for k, v in terms.items():
                    totals[f"generator/{k}"] += float(v.detach()) / self.config.train.n_generator
                totals["generator/loss"] += float(loss.detach()) / self.config.train.n_generator
                seed = future.detach()
        finally:
            _frozen(critic, False)
            _frozen(classifier, False)
        return dict(totals)

    @torch.no_grad()
    def _update_average(self, updates: int) -> None:
        """Exponential moving average of the generator's weights (train.ema), used to sample.

        ``updates``: generator updates so far, this one included. The decay warms up as
        min(ema, (1 + n) / (w + n)), w = train.ema_warmup (10: TensorFlow's
        ExponentialMovingAverage with num_updates), so a short run's average is not dominated
        by the initial weights: with a fixed 0.999, 67 % of the average after 400 iterations
        would still be the random start. Until the decay reaches ``ema``, w = 2 gives every
        update the same weight (a running mean), w = 3 weights update k by k; 10 keeps about
        the last n / 9."""
        if not self.config.train.ema:
            return
        t = self.config.train
        decay = min(t.ema, (1.0 + updates) / (t.ema_warmup + updates))
        for average, current in zip(self.average.parameters(), self.networks["generator"].parameters()):
            average.lerp_(current, 1.0 - decay)
        for average, current in zip(self.average.buffers(), self.networks["generator"].buffers()):
            average.copy_(current)

    def sampling_generator(self) -> nn.Module:
        return self.networks.get("generator_ema", self.networks["generator"])

    def iteration(self, iteration: int, norms: bool = False) -> dict:
        self._decay_lr(iteration)
        stats: dict[str, float] = defaultdict(float)
        n = self.config.train.n_critic
        for step in range(n):
            last = norms and step == n - 1
            for k, v in self._timed("critic", self.critic_step, iteration, last).items():
                stats[k] += v / (1 if k.startswith("grad_norm") else n)
            for k, v in self._timed("classifier", self.classifier_step, iteration, last).items():
                stats[k] += v / (1 if k.startswith("grad_norm") else n)
        stats.update(self._timed("generator", self.generator_step, iteration, norms))
        return dict(stats)


class SupervisedTrainer(Trainer):
    """The LSTM baseline: minimise the mean squared error between real and predicted futures."""

    kind = "supervised"

    def __init__(self, config: Config, source: PairSource, context: Context) -> None:
        super().__init__(config, source, context)
        t = config.train
        self._add("generator", build_generator(config.model), t.lr, (t.beta1, t.beta2))

    def iteration(self, iteration: int, norms: bool = False) -> dict:
        self._decay_lr(iteration)
        start = time.perf_counter()
        prior, future, control = self._batch()
        predicted = self.wrapped["generator"](prior, control)
        loss = _finite(torch.nn.functional.mse_loss(predicted, future), "mean squared error", iteration)
        self.optimisers["generator"].zero_grad(set_to_none=True)
        loss.backward()
        stats = {"generator/mse": float(loss.detach())}
        if norms:
            stats["grad_norm/generator"] = _gradient_norm(self.networks["generator"])
        self.optimisers["generator"].step()
        self.phase_seconds["generator"] += time.perf_counter() - start
        return stats
