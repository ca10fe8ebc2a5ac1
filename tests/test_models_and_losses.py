import math

import pytest
import torch

from motionsynth.core.errors import ShapeError
from motionsynth.models import (
    AttentionGenerator,
    ControlClassifier,
    Critic,
    LSTMGenerator,
    ModelConfig,
    SelfAttention1d,
    rollout,
)
from motionsynth.training import losses

SMALL = dict(hidden=16, latent=32, noise=4, critic_hidden=16, classifier_hidden=8, lstm_hidden=16, lstm_layers=1)


def test_critic_loss_and_generator_loss_known_values():
    real, fake = torch.tensor([1.0, 3.0]), torch.tensor([0.5, -0.5])
    assert losses.critic_loss(real, fake, torch.tensor(0.2), 10.0).item() == pytest.approx(0.0 - 2.0 + 2.0)
    assert losses.generator_adversarial_loss(fake).item() == pytest.approx(0.0)
    assert losses.generator_adversarial_loss(torch.tensor([2.0, 4.0])).item() == pytest.approx(-3.0)


def test_interpolation_is_per_sample():
    real, fake = torch.ones(2, 3, 4), torch.zeros(2, 3, 4)
    mixed = losses.interpolate(real, fake, torch.tensor([0.25, 1.0]))
    assert torch.all(mixed[0] == 0.25) and torch.all(mixed[1] == 1.0)


def test_gradient_penalty_against_a_double_backward_reference():
    # D(x) = a/2 ||x||^2: grad = a x, so L_gp = mean((a ||x_i|| - 1)^2) and dL/da = mean(2 (a ||x_i|| - 1) ||x_i||)
    a = torch.tensor(0.7, requires_grad=True)
    x = torch.tensor([[[3.0, 4.0]], [[0.0, 1.0]]])  # norms 5 and 1
    penalty = losses.gradient_penalty(lambda m: 0.5 * a * m.pow(2).flatten(1).sum(1), x)
    assert penalty.item() == pytest.approx(((0.7 * 5 - 1) ** 2 + (0.7 - 1) ** 2) / 2)
    (grad,) = torch.autograd.grad(penalty, a)
    assert grad.item() == pytest.approx((2 * (0.7 * 5 - 1) * 5 + 2 * (0.7 - 1) * 1) / 2)
    linear = torch.nn.Linear(6, 1)
    m = torch.randn(5, 3, 2)
    expected = ((linear.weight.norm() - 1) ** 2).item()  # a linear critic's gradient is its weight
    assert losses.gradient_penalty(lambda v: linear(v.flatten(1)).squeeze(-1), m).item() == pytest.approx(
        expected, rel=1e-5
    )


def test_skeleton_loss_both_forms_by_hand():
    bones = [(0, 1), (1, 2)]
    reference = torch.tensor([[[0.0, 0, 0], [1, 0, 0], [1, 1, 0]]])  # lengths 1, 1
    future = torch.tensor(
        [[[[0.0, 0, 0], [0, 2, 0], [0, 2, 1]], [[0.0, 0, 0], [1, 0, 0], [1, 1, 0]]]]
    )  # frame 0: lengths 2, 1
    # length form: frame 0 |1-2| + |1-1| = 1, frame 1: 0 -> mean over T = 0.5
    assert losses.skeleton_loss(reference, future, bones, "length").item() == pytest.approx(0.5)
    # vector form: frame 0 ||(1,0,0)-(0,2,0)|| + ||(0,1,0)-(0,0,1)|| = sqrt(5) + sqrt(2); frame 1: 0
    assert losses.skeleton_loss(reference, future, bones, "vector").item() == pytest.approx(
        (math.sqrt(5) + math.sqrt(2)) / 2
    )
    with pytest.raises(ShapeError):
        losses.skeleton_loss(reference[:, :2], future, bones)


def test_blend_and_classification_losses_by_hand():
    prior = torch.zeros(2, 3, 2)
    future = torch.tensor([[[3.0, 4.0], [9, 9]], [[0.0, 1.0], [9, 9]]])
    assert losses.blend_loss(prior, future).item() == pytest.approx((25 + 1) / 2)
    control = torch.tensor([[1.0, 0, 0, 1], [0, 1, 1, 0]])
    fields = {"action": slice(0, 2), "affect": slice(2, 4)}
    assert losses.classification_loss(torch.zeros(2, 4), control, fields).item() == pytest.approx(2 * math.log(2))
    logits = torch.tensor([[5.0, 0, 0, 5], [0, 5, 0, 5]])
    assert losses.classification_accuracy(logits, control, fields) == 0.5


def test_attention_with_zero_gamma_is_the_identity():
    block = SelfAttention1d(16, reduction=4)
    x = torch.randn(3, 16, 10)
    assert torch.equal(block(x), x)
    assert torch.allclose(block.attention_map(x).sum(dim=1), torch.ones(3, 10))
    with torch.no_grad():
        block.gamma.fill_(0.5)
    assert not torch.allclose(block(x), x)
    with pytest.raises(ShapeError, match=r"must have shape \(\*, 16, \*\), got \(3, 8, 10\)"):
        block(torch.randn(3, 8, 10))


@pytest.mark.parametrize("kind", ["attention", "lstm"])
def test_generator_contract(kind):
    """Every generator: (B, P, C) + (B, Y) [+ noise] -> (B, F, C); checks shapes; learns."""
    config = ModelConfig(kind=kind, **SMALL)
    generator = AttentionGenerator(config) if kind == "attention" else LSTMGenerator(config)
    prior, control = torch.randn(5, 25, 45), torch.eye(4)[[0, 1, 2, 3, 0]]
    noise = torch.randn(5, config.noise)
    future = generator(prior, control, noise)
    assert future.shape == (5, 25, 45) and torch.isfinite(future).all()
    assert torch.equal(generator(prior, control, noise), future)  # deterministic given noise
    assert not torch.allclose(generator(prior, torch.eye(4)[[1, 2, 3, 0, 1]], noise), future)  # control matters
    future.pow(2).mean().backward()
    assert all(p.grad is not None for p in generator.parameters() if p.requires_grad)
    with pytest.raises(ShapeError, match="prior must have shape"):
        generator(torch.randn(5, 24, 45), control)
    with pytest.raises(ShapeError, match="control must have shape"):
        generator(prior, torch.eye(3))
    with torch.no_grad():
        steps = [generator(prior, control, noise)]
        history = torch.cat([prior, steps[0]], 1)
        steps.append(generator(history[:, -25:], control, noise))
        rolled = rollout(generator, prior, control, 2, lambda _: noise)
    assert torch.allclose(rolled, torch.cat(steps, 1), atol=1e-6)  # rollout == step-by-step


def test_noise_changes_the_attention_generator_and_residual_anchors_it():
    config = ModelConfig(residual=True, **SMALL)
    generator = AttentionGenerator(config)
    prior, control = torch.randn(2, 25, 45), torch.eye(4)[:2]
    a, b = generator(prior, control, torch.randn(2, 4)), generator(prior, control, torch.randn(2, 4))
    assert not torch.allclose(a, b)
    literal = AttentionGenerator(
        ModelConfig(noise=0, attention=False, **{k: v for k, v in SMALL.items() if k != "noise"})
    )
    assert literal(prior, control).shape == (2, 25, 45)
    assert not any(isinstance(m, SelfAttention1d) for m in literal.modules())


def test_critic_and_classifier_shapes():
    config = ModelConfig(**SMALL)
    assert Critic(config)(torch.randn(3, 50, 45)).shape == (3,)
    assert ControlClassifier(config)(torch.randn(3, 25, 45)).shape == (3, 4)
    with pytest.raises(ShapeError, match="critic input"):
        Critic(config)(torch.randn(3, 25, 45))
    assert any(isinstance(m, SelfAttention1d) for m in Critic(config).modules())
