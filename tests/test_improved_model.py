"""The improved model: skeleton-exact generator, sequence critic, rollout trainer, EMA decay."""

import json

import numpy as np
import pytest
import torch

from motionsynth import ConfigError
from motionsynth.core.errors import ShapeError
from motionsynth.core.skeleton import BML15, bone_lengths
from motionsynth.data.prepare import PrepareOptions, load_prepared, prepare, save_prepared
from motionsynth.evaluation import quality
from motionsynth.evaluation.metrics import joint_angles
from motionsynth.generation import Synthesizer
from motionsynth.generation.timeline import Segment, roll
from motionsynth.models import KinematicGenerator, ModelConfig, SequenceCritic, rollout
from motionsynth.models.kinematic import tree_order
from motionsynth.models.posterior import PosteriorEncoder, kl_between, kl_to_standard_normal
from motionsynth.training import losses
from motionsynth.training.checkpoint import latest_checkpoint, load_checkpoint
from motionsynth.training.config import Config
from motionsynth.training.distributed import Context
from motionsynth.training.run import _session, fit_to_data, resume, train
from motionsynth.training.trainers import average_updates
from tests.helpers import recording

SMALL = ["model.hidden=16", "model.latent=32", "model.noise=4", "model.critic_hidden=16", "model.classifier_hidden=8",
         "train.batch_size=8", "train.log_every=1", "train.checkpoint_every=2", "train.sample_every=4"]  # fmt: skip
# one generator update per generator step (the preset makes two), for tests that read that update's terms
ONE_UPDATE = ["train.n_generator=1"]


@pytest.fixture(scope="module")
def prepared(tmp_path_factory):
    motions = [recording(a, "neutral", s) for s in range(3) for a in ("walk", "knock", "lift", "throw")]
    data = prepare(motions, PrepareOptions(test_subjects=(motions[-1].subject,)), progress=False)
    return save_prepared(data, tmp_path_factory.mktemp("data") / "prepared")


def _random_generator(seed=0, **options):
    torch.manual_seed(seed)
    g = KinematicGenerator(ModelConfig(kind="kinematic", hidden=16, latent=16, noise=4, **options))
    mean, std = torch.randn(45) * 0.3, torch.rand(45) * 0.3 + 0.05
    g.set_normaliser(mean, std)
    with torch.no_grad():  # large output weights: far from the initial 'hold the pose'
        g.decoder_out[-1].weight.normal_(0, 0.5)
    return g, mean, std


def test_tree_order_places_every_joint_once_from_any_root():
    for root in (1, 8, 4):
        order = tree_order(BML15.parents, root)
        placed = [root] + [new for _, new, _, _ in order]
        assert sorted(placed) == list(range(15))
        known = {root}
        for start, new, _, _ in order:
            assert start in known
            known.add(new)


def test_kinematic_generator_keeps_the_seed_bones_over_a_long_rollout():
    g, mean, std = _random_generator()
    seed = torch.randn(3, 25, 45)
    with torch.no_grad():
        future = rollout(g, seed, torch.eye(4)[:3], 12, lambda _: torch.randn(3, 4))
    assert future.shape == (3, 300, 45)
    metres = (torch.cat([seed, future], 1) * std + mean).view(3, 325, 15, 3).double().numpy()
    reference = bone_lengths(metres[:, :25], BML15.bones).mean(axis=1)  # the seed's mean lengths
    generated = bone_lengths(metres[:, 25:], BML15.bones)
    assert np.abs(generated / reference[:, None] - 1).max() < 1e-4
    assert float(future.std(dim=1).mean()) > 0.05  # it moves: the check is not passed by a frozen output


def test_kinematic_generator_root_moves_in_normalised_units_and_output_is_finite():
    g, mean, std = _random_generator(1)
    out = g(torch.zeros(2, 25, 45), torch.eye(4)[:2], torch.randn(2, 4))
    assert torch.isfinite(out).all()
    with pytest.raises(ValueError, match="channels must be 45"):
        KinematicGenerator(ModelConfig(kind="kinematic", channels=30))


def test_detail_head_keeps_bones_exact_changes_with_its_noise_and_stays_bounded():
    torch.manual_seed(2)
    config = ModelConfig(kind="kinematic", hidden=16, latent=16, noise=4, smoothing=2.0, detail=3, detail_bound=0.02)
    assert config.noise_inputs == 4 + 3 * 25
    assert ModelConfig(kind="lstm", noise=4).noise_inputs == 0
    with pytest.raises(ConfigError, match="model.detail applies to the kinematic generator only"):
        ModelConfig(kind="lstm", detail=3)  # refused, not ignored
    g = KinematicGenerator(config)
    g.set_normaliser(torch.zeros(45), torch.ones(45))
    with torch.no_grad():  # saturate the detail head: every change at its bound
        g.detail_out[-2].weight.normal_(0, 50.0)
    seed = torch.randn(2, 25, 45) * 0.2
    code = torch.randn(2, 4)
    outputs = [g(seed, torch.eye(4)[:2], torch.cat([code, torch.randn(2, 75)], 1)) for _ in range(2)]
    metres = [o.detach().view(2, 25, 15, 3).double().numpy() for o in outputs]
    reference = bone_lengths(seed.view(2, 25, 15, 3).double().numpy(), BML15.bones).mean(axis=1)
    for m in metres:
        assert np.abs(bone_lengths(m, BML15.bones) / reference[:, None] - 1).max() < 1e-4
    pelvis = BML15.index("pelvis")
    units = [g.bone_vectors(torch.as_tensor(m)) for m in metres]
    units = [(u / u.norm(dim=-1, keepdim=True)).numpy() for u in units]
    turn = np.linalg.norm(units[0] - units[1], axis=-1).max()  # each sample within the bound of the same mean
    assert 0.02 < turn < 1.05 * 2 * np.sqrt(3) * 0.02  # fresh per-frame noise turns bones, within the bound
    assert np.abs(metres[0][:, :, pelvis] - metres[1][:, :, pelvis]).max() > 1e-4  # and moves the root
    with pytest.raises(ValueError, match="noise"):
        g(seed, torch.eye(4)[:2], torch.randn(2, 4))  # the per-frame noise is part of the input


def _continued(seed: torch.Tensor, torch_seed: int, scale: float, **options):
    """A small kinematic generator (identity normaliser, output weights drawn with std ``scale``,
    far from the initial 'hold the pose') and its continuation of ``seed`` as (B, 25, 15, 3)."""
    torch.manual_seed(torch_seed)
    g = KinematicGenerator(ModelConfig(kind="kinematic", hidden=16, latent=16, noise=4, **options))
    g.set_normaliser(torch.zeros(45), torch.ones(45))
    g.unramped_first = []  # recorded with seam_ramp (the trainer's blend term reads it)
    with torch.no_grad():
        g.decoder_out[-1].weight.normal_(0, scale)
        out = g(seed, torch.eye(4)[: len(seed)], torch.randn(len(seed), 4))
    return g, out.view(len(seed), 25, 15, 3)


def test_step_bound_keeps_every_direction_within_its_angle_of_the_seed():
    seed = torch.randn(4, 25, 45) * 0.3
    bound = 0.3  # each of 3 components within 0.3: at most asin(0.3 * sqrt(3)) = 31.3 degrees away

    def largest_turn(step_bound):
        g, out = _continued(seed, 5, 0.5, step_bound=step_bound)
        last = g.bone_vectors(seed.view(4, 25, 15, 3)[:, -1:])
        now = g.bone_vectors(out)
        cos = (now * last).sum(-1) / (now.norm(dim=-1) * last.norm(dim=-1))
        return float(torch.rad2deg(torch.arccos(cos.clamp(-1, 1))).max())

    assert largest_turn(0.0) > 60.0
    assert largest_turn(bound) <= np.degrees(np.arcsin(bound * np.sqrt(3))) + 1e-3
    with pytest.raises(ConfigError, match="model.step_bound"):
        ModelConfig(kind="kinematic", step_bound=-1.0)


def _bent(bound_first: bool, scale: float) -> tuple[torch.Tensor, torch.Tensor]:
    """A smoothed, bounded generator with large random output weights: its seed's last bone
    directions and its output's, (4, T, 14, 3) unit vectors."""
    seed = torch.randn(4, 25, 45) * 0.3
    g, out = _continued(seed, 5, scale, step_bound=0.3, smoothing=2.0, bound_first=bound_first)
    last, now = g.bone_vectors(seed.view(4, 25, 15, 3)[:, -1:]), g.bone_vectors(out)
    return last / last.norm(dim=-1, keepdim=True), now / now.norm(dim=-1, keepdim=True)


def test_bound_first_keeps_the_bound_and_no_turn_gets_sharper_with_larger_outputs():
    limit = np.degrees(np.arcsin(0.3 * np.sqrt(3)))
    sharpest = {}
    for bound_first in (False, True):
        for scale in (0.5, 10.0):
            last, now = _bent(bound_first, scale)
            turn = torch.rad2deg(torch.arccos((now * last).sum(-1).clamp(-1, 1))).max()
            assert turn <= limit + 1e-3  # a Gaussian average of bounded outputs stays bounded
            sharpest[bound_first, scale] = float((now[:, 2:] - 2 * now[:, 1:-1] + now[:, :-2]).norm(dim=-1).max())
    # after the low-pass, a saturating tanh turns smooth outputs into near-steps: sharper as they grow
    assert sharpest[False, 10.0] > 5 * sharpest[True, 10.0]
    assert sharpest[True, 10.0] < 1.2 * sharpest[True, 0.5]  # before it, the low-pass caps the sharpness


def test_prefix_corruption_hides_the_seed_from_the_encoder_in_training_only():
    torch.manual_seed(0)
    seed = torch.randn(512, 25, 45) * 0.3
    options = {"prefix_dropout": 0.4, "prefix_noise": 0.1}
    g = KinematicGenerator(ModelConfig(kind="kinematic", hidden=16, latent=16, noise=4, **options))
    dropped = (g._corrupted(seed) == 0).all(dim=-1)  # frames of the mean pose (no noise)
    g = KinematicGenerator(ModelConfig(kind="kinematic", hidden=16, latent=16, noise=4, prefix_dropout=0.4))
    assert abs(float((g._corrupted(seed) == 0).all(dim=-1).float().mean()) - 0.4) < 0.02
    assert not dropped.any()  # with noise added the dropped frames are not exact zeros
    g = KinematicGenerator(ModelConfig(kind="kinematic", hidden=16, latent=16, noise=4, prefix_noise=0.1))
    assert abs(float((g._corrupted(seed) - seed).std()) - 0.1) < 0.002
    # the kinematics read the clean seed: bones exact, and the first frame continues it
    small = seed[:4]
    _, clean = _continued(small, 5, 0.5)
    g, corrupted = _continued(small, 5, 0.5, **options)  # built the same way: the same weights
    assert g.training
    reference = bone_lengths(small.view(4, 25, 15, 3).double().numpy(), BML15.bones).mean(axis=1)
    assert np.abs(bone_lengths(corrupted.double().numpy(), BML15.bones) / reference[:, None] - 1).max() < 1e-4
    assert not torch.allclose(clean, corrupted)  # the encoder saw another seed
    g.eval()  # sampling sees the seed as it is
    with torch.no_grad():
        torch.manual_seed(1)
        noise = torch.randn(4, 4)
        a = g(small, torch.eye(4), noise)
        b = g(small, torch.eye(4), noise)
        g.config = ModelConfig(kind="kinematic", hidden=16, latent=16, noise=4)
        assert torch.equal(a, b) and torch.equal(a, g(small, torch.eye(4), noise))
    for bad in ("model.prefix_dropout=1", "model.prefix_noise=-0.1"):
        with pytest.raises(ConfigError, match=bad.split("=")[0]):
            Config.from_toml("improved", [bad])


def _context_generator(context=25):
    return _random_generator(context=context)[0].eval()


def _bone_lengths(g, normalised):
    return g.bone_vectors(g.metres(normalised)).norm(dim=-1)  # (B, T, S)


def test_context_lets_the_encoder_read_frames_before_the_seed_and_builds_the_output_from_the_seed():
    g = _context_generator()
    seed, earlier, other = torch.randn(3, 25, 45), torch.randn(3, 25, 45), torch.randn(3, 25, 45)
    control, noise = torch.eye(4)[:3], torch.randn(3, 4)
    with torch.no_grad():
        alone = g(seed, control, noise)  # a real seed: nothing before it
        read = g(torch.cat([earlier, seed], dim=1), control, noise)
        read_other = g(torch.cat([other, seed], dim=1), control, noise)
        partly = g(torch.cat([earlier[:, -10:], seed], dim=1), control, noise)
    assert (read - read_other).abs().max() > 1e-3  # what came before the seed changes the output
    assert (read - alone).abs().max() > 1e-3 and (partly - read).abs().max() > 1e-3
    for out in (alone, read, partly):  # every bone at the seed's own mean length, not the earlier frames'
        torch.testing.assert_close(
            _bone_lengths(g, out),
            _bone_lengths(g, seed).mean(dim=1, keepdim=True).expand(-1, 25, -1),
            atol=1e-4,
            rtol=0,
        )
    with pytest.raises(ShapeError, match="25 to 50 frames, got 51"):
        g(torch.randn(3, 51, 45), control, noise)
    with pytest.raises(ShapeError, match="shape"):  # without the option, only the seed
        _random_generator()[0](torch.randn(3, 26, 45), control, noise)


def test_a_rollout_gives_a_generator_with_context_the_frames_before_each_calls_seed():
    g = _context_generator()
    seed, control, noises = torch.randn(2, 25, 45), torch.eye(4)[:2], torch.randn(4, 2, 4)
    with torch.no_grad():
        rolled = rollout(g, seed, control, 4, lambda step: noises[step])
        history = seed
        for step in range(4):  # one call at a time, each reading the last 50 frames there are
            history = torch.cat([history, g(history[:, -50:], control, noises[step])], dim=1)
        torch.testing.assert_close(rolled, history[:, 25:])
        seed_only = seed
        for step in range(4):
            seed_only = torch.cat([seed_only, g(seed_only[:, -25:], control, noises[step])], dim=1)
    assert (rolled[:, 25:] - seed_only[:, 50:]).abs().max() > 1e-3  # the later calls did read their context
    torch.testing.assert_close(rolled[:, :25], seed_only[:, 25:50])  # the first had none to read


def test_a_rollout_that_keeps_part_of_each_call_continues_from_the_frames_it_kept():
    g, _, _ = _random_generator()
    g.eval()
    seed, control, noises = torch.randn(2, 25, 45), torch.eye(4)[:2], torch.randn(9, 2, 4)
    with torch.no_grad():
        rolled = rollout(g, seed, control, 4, lambda call: noises[call], keep=12)
        history = seed
        for call in range(9):  # 100 frames at 12 a call: 9 calls, the last cut to 4 frames
            history = torch.cat([history, g(history[:, -25:], control, noises[call])[:, :12]], dim=1)
        torch.testing.assert_close(rolled, history[:, 25:125])
        whole = rollout(g, seed, control, 4, lambda call: noises[call])
    assert rolled.shape == whole.shape == (2, 100, 45)
    torch.testing.assert_close(rolled[:, :12], whole[:, :12])  # the first call's first frames are the same
    assert (rolled[:, 12:25] - whole[:, 12:25]).abs().max() > 1e-3  # then the second call takes over
    torch.testing.assert_close(rollout(g, seed, control, 4, lambda call: noises[call], keep=25), whole)
    with pytest.raises(ValueError, match="one control for all"):
        rollout(g, seed, torch.eye(4)[:2, None].expand(2, 4, 4), 4, keep=12)
    for bad in (0, 26):  # none (no count of calls) or more than a call makes (too few calls: a short rollout)
        with pytest.raises(ValueError, match=f"1 to model.future \\(25\\) frames of each call, got {bad}"):
            rollout(g, seed, control, 4, keep=bad)


def test_random_seams_cut_every_training_rollout_where_the_blend_term_and_encoded_noise_follow(prepared):
    options = ["train.random_seams=10", "loss.reconstruction=2.0", "loss.reconstruction_share=1.0", "train.replay=0.0"]
    trainer = _session(Config.from_toml("improved", [*options, *SMALL, *ONE_UPDATE]), prepared,
                       Context(0, 1, torch.device("cpu"))).trainer  # fmt: skip
    draws = [trainer._keep() for _ in range(200)]
    assert min(draws) == 10 and max(draws) == 25  # every count from the least to the whole call
    called = []
    generator = trainer.networks["generator"]
    hook = generator.register_forward_hook(lambda module, args, out: called.append(args[2][:, :4].clone()))
    torch.manual_seed(0)
    trainer.random.manual_seed(3)
    keep = trainer._keep()
    trainer.random.manual_seed(3)
    terms = trainer.generator_step(0, False)
    hook.remove()
    assert all(np.isfinite(v) for v in terms.values())
    assert len(called) == -(-100 // keep)  # as many calls as 100 frames at keep a call take
    chunk_of = [j * keep // 25 for j in range(len(called))]  # every row encoded: each call the code of its chunk
    for j in range(1, len(called)):
        assert torch.equal(called[j], called[j - 1]) == (chunk_of[j] == chunk_of[j - 1])
    called.clear()
    hook = generator.register_forward_hook(lambda module, args, out: called.append(out.shape[1]))
    trainer.random.manual_seed(4)
    keep = trainer._keep()
    trainer.random.manual_seed(4)
    trainer.critic_step(0, False)  # the critic judges rollouts cut the same way
    hook.remove()
    assert len(called) == -(-100 // keep)
    # the blend term's seams every keep frames: a jump at frame 25 + keep counts, one at a multiple of 25 not
    t = torch.arange(125, dtype=torch.float32)[None, :, None].expand(2, 125, 45)
    steady = 0.01 * t
    jumped = steady.clone()
    jumped[:, 25 + 10 :] += 0.3
    seams = len(range(25, 125, 10))
    assert float(trainer._blend(jumped[:, :25], jumped[:, 25:], keep=10)) == pytest.approx(45 * 0.09 / seams, rel=1e-4)
    assert float(trainer._blend(jumped[:, :25], jumped[:, 25:])) < 1e-8  # at every 25 frames the jump is missed
    with pytest.raises(ConfigError, match="train.random_seams must be 0 .off. or 1 to model.future .25."):
        Config.from_toml("improved", ["train.random_seams=26"])
    with pytest.raises(ConfigError, match="cannot be combined with loss.phase, model.learned_prior"):
        Config.from_toml("improved", ["train.random_seams=10", "loss.phase=1.0", "model.learned_prior=true"])
    with pytest.raises(ConfigError, match="train.random_seams cuts the rollout trainer"):
        Config.from_toml("paper", ["train.random_seams=10"])


def test_a_timeline_gives_a_generator_with_context_the_frames_it_has_at_each_segments_rate():
    seen = []

    def call(history, control):
        seen.append(history.shape[1])
        return np.repeat(history[:, -1:], 25, axis=1)

    seeds = np.random.default_rng(0).normal(size=(2, 25, 45))
    segments, controls = [Segment("knock", 3.0), Segment("walk", 2.0)], np.eye(4)[:2]
    for context, expected in ((0, [25] * 10), (25, [25] + [50] * 9)):  # 3 calls at 30 fps to 3.3 s, 7 at 100 fps
        seen.clear()
        roll(call, seeds, 30.0, segments, controls, [30.0, 100.0], 25, 25, 0, 100.0, context=context)
        assert seen == expected


def test_prefix_corrupted_training_resumes_to_the_same_weights(prepared, tmp_path):
    settings = ["model.prefix_dropout=0.5", "model.prefix_noise=0.1", *SMALL, *ONE_UPDATE]
    whole = train(Config.from_toml("improved", ["train.iterations=4", *settings]), prepared, tmp_path / "a",
                  progress=False)  # fmt: skip
    half = train(Config.from_toml("improved", ["train.iterations=2", *settings]), prepared, tmp_path / "b",
                 progress=False)  # fmt: skip
    resume(half, iterations=4, progress=False)
    a, b = load_checkpoint(latest_checkpoint(whole)), load_checkpoint(latest_checkpoint(half))
    for key, value in a["trainer"]["networks"]["generator"].items():
        assert torch.equal(value, b["trainer"]["networks"]["generator"][key]), key
    plain = train(Config.from_toml("improved", ["train.iterations=4", *SMALL, *ONE_UPDATE]), prepared, tmp_path / "c",
                  progress=False)  # fmt: skip
    other = load_checkpoint(latest_checkpoint(plain))["trainer"]["networks"]["generator"]
    assert any(not torch.equal(v, other[k]) for k, v in a["trainer"]["networks"]["generator"].items())


def test_sequence_critic_scores_any_length_per_sample():
    critic = SequenceCritic(ModelConfig(critic_hidden=8))
    control = torch.eye(4)[[0, 1, 2]]
    for frames in (50, 125, 300):
        assert critic(torch.randn(3, frames, 45), control).shape == (3,)
    a = torch.randn(2, 125, 45)
    b = a.clone()
    b[1] += torch.randn(125, 45)  # changing sample 1 leaves sample 0's score alone (no batch statistics)
    assert torch.allclose(critic(a, control[:2])[0], critic(b, control[:2])[0])


def test_critic_projection_adds_the_controls_embedding_times_the_pooled_features():
    torch.manual_seed(0)
    plain = SequenceCritic(ModelConfig(critic_hidden=8))
    projected = SequenceCritic(ModelConfig(critic_hidden=8, critic_projection=True))
    projected.load_state_dict(plain.state_dict(), strict=False)  # the same layers, plus the projection
    motion, control = torch.randn(3, 60, 45), torch.eye(4)[[0, 1, 3]]
    with torch.no_grad():
        projected.project.weight.zero_()
        assert torch.allclose(projected(motion, control), plain(motion, control))
        projected.project.weight.normal_()
        half, quarter = plain.features(motion, control)  # the layers the two critics share
        pooled = torch.cat([half.mean(2), quarter.mean(2)], 1)
        expected = plain(motion, control) + (pooled * projected.project.weight[:, [0, 1, 3]].T).sum(1)
        assert torch.allclose(projected(motion, control), expected, atol=1e-5)
        # the label now changes the score through the projection, not only through the input channels
        other = torch.eye(4)[[1, 0, 2]]
        assert not torch.allclose(
            projected(motion, other) - plain(motion, other), projected(motion, control) - plain(motion, control)
        )


def test_critic_lags_add_the_change_of_pose_over_each_lag_to_the_critics_inputs():
    torch.manual_seed(0)
    plain = SequenceCritic(ModelConfig(critic_hidden=8))
    lagged = SequenceCritic(ModelConfig(critic_hidden=8, critic_lags=(8, 25)))
    motion, control = torch.randn(3, 60, 45), torch.eye(4)[[0, 1, 3]]
    channels = lagged.channels(motion)
    assert lagged.inputs == 5 * 45 + 4 and channels.shape == (3, 5 * 45, 60)
    assert torch.equal(channels[:, : 3 * 45], plain.channels(motion))  # pose, velocity, acceleration as before
    eight, twenty_five = channels[:, 3 * 45 : 4 * 45].transpose(1, 2), channels[:, 4 * 45 :].transpose(1, 2)
    assert torch.allclose(eight[:, 8:], 4.0 / 8**0.5 * (motion[:, 8:] - motion[:, :-8]))
    assert torch.allclose(eight[:, :8], 4.0 / 8**0.5 * (motion[:, :8] - motion[:, :1]))  # against the first frame
    assert torch.allclose(twenty_five[:, 25:], 0.8 * (motion[:, 25:] - motion[:, :-25]))
    assert lagged(motion, control).shape == (3,)
    with pytest.raises(ConfigError, match=r"model.critic_lags must be frame lags of 2 to 500 .* got \[1, 8\]"):
        ModelConfig(critic_lags=(1, 8))
    with pytest.raises(ConfigError, match="model.critic_lags applies to the sequence critic of train.algorithm"):
        Config.from_toml("paper", ["model.critic_lags=[8]"])
    assert Config.from_toml("improved", ["model.critic_lags=[8, 25]"]).model.critic_lags == (8, 25)


def test_critic_global_adds_an_mlp_of_the_pooled_features_and_the_control():
    torch.manual_seed(0)
    plain = SequenceCritic(ModelConfig(critic_hidden=8))
    whole = SequenceCritic(ModelConfig(critic_hidden=8, critic_global=True))
    whole.load_state_dict(plain.state_dict(), strict=False)
    motion, control = torch.randn(3, 60, 45), torch.eye(4)[[0, 1, 3]]
    with torch.no_grad():
        half, quarter = plain.features(motion, control)
        pooled = torch.cat([half.mean(2), quarter.mean(2)], 1)
        inner, outer = whole.whole[0], whole.whole[2]
        hidden = torch.nn.functional.leaky_relu(torch.cat([pooled, control], 1) @ inner.weight.T + inner.bias, 0.2)
        expected = plain(motion, control) + (hidden @ outer.weight.T + outer.bias).squeeze(-1)
        assert torch.allclose(whole(motion, control), expected, atol=1e-5)
        assert not torch.allclose(whole(motion, control), plain(motion, control), atol=1e-3)


def test_critic_spread_scores_the_spread_of_each_labels_samples_within_their_own_set(prepared):
    torch.manual_seed(0)
    plain = SequenceCritic(ModelConfig(critic_hidden=8))
    spread = SequenceCritic(ModelConfig(critic_hidden=8, critic_spread=True))
    spread.load_state_dict(plain.state_dict(), strict=False)  # the same layers, plus the spread's score
    motion, control = torch.randn(6, 60, 45), torch.eye(4)[[0, 0, 1, 0, 1, 2]]
    sets = torch.tensor([0, 0, 0, 1, 1, 1])
    with torch.no_grad():
        spread.spread.weight.normal_()
        half, quarter = plain.features(motion, control)
        pooled = torch.cat([half.mean(2), quarter.mean(2)], 1)
        # samples 0 and 1 share label and set; 2 and 4 share a label but not a set; 3 and 5 are alone
        expected = plain(motion, control)
        std = pooled[[0, 1]].std(dim=0)
        expected[[0, 1]] += (spread.spread.weight[0] * std).sum()
        assert torch.allclose(spread(motion, control, sets), expected, atol=1e-4)
        # without sets, 0, 1 and 3 are one group and 2 and 4 another
        alone = spread(motion, control)
        assert torch.allclose(alone[5], plain(motion, control)[5], atol=1e-5)
        assert torch.allclose(
            alone[2] - plain(motion, control)[2], (spread.spread.weight[0] * pooled[[2, 4]].std(0)).sum(), atol=1e-4
        )
        # the spread is what a sample alone cannot show: a batch of copies scores as if alone
        copies = motion[[0, 0, 0]]
        twins = torch.eye(4)[[0, 0, 0]]
        assert torch.allclose(spread(copies, twins), plain(copies, twins), atol=1e-6)
    # the critic step keeps its real and generated sequences apart
    config = Config.from_toml("improved", ["model.critic_spread=true", *SMALL])
    trainer = _session(config, prepared, Context(rank=0, world=1, device=torch.device("cpu"))).trainer
    seen = []
    trainer.networks["critic"].register_forward_pre_hook(lambda module, args: seen.append(args))
    trainer.critic_step(0, False)
    motion, control, sets = seen[0]
    b = len(motion) // 2
    assert sets.tolist() == [0] * b + [1] * b


def test_twin_classifier_learns_generated_chunks_and_the_generator_ascends_its_loss(prepared):
    config = Config.from_toml("improved", ["loss.twin=2.0", *SMALL, *ONE_UPDATE])
    trainer = _session(config, prepared, Context(rank=0, world=1, device=torch.device("cpu"))).trainer
    twin, classifier = trainer.networks["twin"], trainer.networks["classifier"]
    cut, chunking = [], trainer._chunks
    trainer._chunks = lambda frames, control: cut.append(chunking(frames, control)) or cut[-1]
    outputs = []
    twin.register_forward_hook(lambda module, args, out: outputs.append(out.detach()))
    before = {n: [p.detach().clone() for p in trainer.networks[n].parameters()] for n in ("twin", "classifier")}
    stats = trainer.critic_step(0, False)
    # the twin learns on the critic step's generated chunks (4 per rollout); the classifier is not touched
    chunks, labels = cut[0]
    assert chunks.shape == (4 * config.train.batch_size, config.model.future, config.model.channels)
    assert not chunks.requires_grad
    cross_entropy = float(losses.classification_loss(outputs[0], labels, trainer.fields))
    assert stats["twin/loss"] == pytest.approx(cross_entropy, rel=1e-5)
    assert any(not torch.equal(a, b) for a, b in zip(before["twin"], twin.parameters()))
    assert all(torch.equal(a, b) for a, b in zip(before["classifier"], classifier.parameters()))
    # the generator step: minus the twin's cross-entropy on the generator's own chunks, weighted in
    cut.clear(), outputs.clear()
    totals = trainer.generator_step(0, False)
    (chunks, labels), logits = cut[0], outputs[0]
    assert chunks.requires_grad and all(p.requires_grad for p in twin.parameters())  # frozen during the step only
    cross_entropy = float(losses.classification_loss(logits, labels, trainer.fields))
    assert totals["generator/twin"] == pytest.approx(-cross_entropy, rel=1e-5)
    w = config.loss
    expected = (totals["generator/adversarial"] + w.blend * totals["generator/blend"]
                + w.classification * totals["generator/classification"] + w.contact * totals["generator/contact"]
                + w.twin * totals["generator/twin"] + w.reconstruction * totals["generator/reconstruction"]
                + w.reconstruction * w.reconstruction_kl * totals["generator/kl"])  # fmt: skip
    assert totals["generator/loss"] == pytest.approx(expected, rel=1e-5)
    _refused_off_the_rollout_trainer_and_when_negative("twin")


def test_classification_target_real_asks_each_chunk_for_the_real_windows_belief(prepared):
    config = Config.from_toml("improved", ["loss.classification_target='real'", *SMALL, *ONE_UPDATE])
    trainer = _session(config, prepared, Context(rank=0, world=1, device=torch.device("cpu"))).trainer
    classifier, b, chunks = trainer.networks["classifier"], config.train.batch_size, config.train.rollout_chunks
    batches, real = [], trainer._real
    trainer._real = lambda: batches.append(real()) or batches[-1]
    # the second half of the seeds replayed (here: the real seeds played backwards)
    trainer._seeds = lambda prior, control, iteration: (
        torch.cat([prior[: b // 2], prior[b // 2 :].flip(1)]),
        control,
        (torch.arange(b) >= b // 2).long(),
    )
    outputs = []
    classifier.register_forward_hook(lambda module, args, out: outputs.append((args[0].detach(), out.detach())))
    totals = trainer.generator_step(0, False)
    (_, future, control), ((seen, believed), (_, logits)) = batches[0], outputs
    assert torch.equal(seen, future.reshape(b * chunks, config.model.future, -1))  # the real windows' chunks
    target = torch.softmax(believed, dim=1)
    labels = control.repeat_interleave(chunks, dim=0)
    replayed = torch.arange(b * chunks) >= b // 2 * chunks
    target[replayed] = labels[replayed]
    expected = -(target * torch.log_softmax(logits, dim=1)).sum(dim=1).mean()
    assert totals["generator/classification"] == pytest.approx(float(expected), rel=1e-5)
    assert not torch.allclose(target[~replayed], labels[~replayed])  # a belief, not the label
    with pytest.raises(ConfigError, match="loss.classification_target = 'real' applies to train.algorithm"):
        Config.from_toml("paper", ["loss.classification_target='real'"])
    with pytest.raises(ConfigError, match="loss.classification_target must be 'label' or 'real', got 'soft'"):
        Config.from_toml("improved", ["loss.classification_target='soft'"])


def test_classification_over_the_rollout_judges_each_rollouts_mean_chunk_logits(prepared):
    config = Config.from_toml("improved", ["loss.classification_over='rollout'", *SMALL, *ONE_UPDATE])
    trainer = _session(config, prepared, Context(rank=0, world=1, device=torch.device("cpu"))).trainer
    b, chunks = config.train.batch_size, config.train.rollout_chunks
    batches, real = [], trainer._real
    trainer._real = lambda: batches.append(real()) or batches[-1]
    outputs, classifier = [], trainer.networks["classifier"]
    with torch.no_grad():  # chunks that differ (a generator far from holding the seed pose), a confident classifier
        trainer.networks["generator"].decoder_out[-1].weight.normal_(0, 0.5)
        for p in classifier.parameters():
            p.mul_(4.0)
    classifier.register_forward_hook(lambda module, args, out: outputs.append(out.detach()))
    totals = trainer.generator_step(0, False)
    (_, _, control), (logits,) = batches[0], outputs
    assert logits.shape == (b * chunks, control.shape[1])  # the classifier still reads 25-frame chunks
    labels = control.argmax(dim=1)
    expected = torch.nn.functional.cross_entropy(logits.view(b, chunks, -1).mean(dim=1), labels)
    assert totals["generator/classification"] == pytest.approx(float(expected), rel=1e-5)
    # one confident chunk of the label and three still (uniform) ones: a recognisable rollout, cheaper as a whole
    rollout = torch.tensor([[5.0, 0, 0, 0], [0, 0, 0, 0], [0, 0, 0, 0], [0, 0, 0, 0]])
    label = torch.zeros(4, dtype=torch.long)
    whole = torch.nn.functional.cross_entropy(trainer._scoped(rollout), label[:1])
    assert float(whole) == pytest.approx(
        float(torch.nn.functional.cross_entropy(rollout.mean(0, keepdim=True), label[:1]))
    )
    assert float(whole) < 0.9 < float(torch.nn.functional.cross_entropy(rollout, label))  # 0.88 against 1.04
    with pytest.raises(ConfigError, match="loss.classification_over = 'rollout' applies to train.algorithm"):
        Config.from_toml("paper", ["loss.classification_over='rollout'"])
    with pytest.raises(ConfigError, match="loss.classification_over must be 'chunk' or 'rollout', got 'clip'"):
        Config.from_toml("improved", ["loss.classification_over='clip'"])


def test_shifted_classification_windows_straddle_the_seams_and_the_real_windows_shift_alike(prepared):
    options = ["loss.classification_windows='shifted'", "loss.classification_target='real'", *SMALL, *ONE_UPDATE]
    config = Config.from_toml("improved", options)
    trainer = _session(config, prepared, Context(rank=0, world=1, device=torch.device("cpu"))).trainer
    f, chunks = config.model.future, config.train.rollout_chunks
    batches, real, shifts, drawn, rolled = [], trainer._real, [], trainer._shifts, []
    trainer._real = lambda: batches.append(real()) or batches[-1]
    trainer._shifts = lambda batch: shifts.append(drawn(batch)) or shifts[-1]
    trainer.rollout.register_forward_hook(lambda module, args, out: rolled.append((args[0], out.detach())))
    seen = []
    trainer.networks["classifier"].register_forward_hook(lambda module, args, out: seen.append(args[0].detach()))
    trainer.generator_step(0, False)
    (prior, future, _), (shift,), ((seeds, fake),), (real_windows, windows) = batches[0], shifts, rolled, seen
    assert len(shift.unique()) > 1
    assert drawn(5000).unique().tolist() == list(range(f))  # 0 (the aligned chunk) to f - 1 frames before it

    def expected(before, frames):  # row i's windows start shift[i] frames before each of its chunks
        sequence = torch.cat([before, frames], 1)
        p = before.shape[1]
        return torch.stack([sequence[i, p - s + k * f : p - s + (k + 1) * f] for i, s in enumerate(shift.tolist())
                            for k in range(chunks)])  # fmt: skip

    assert torch.equal(windows, expected(seeds, fake))
    assert torch.equal(real_windows, expected(prior, future))
    assert not torch.equal(windows, fake.reshape(-1, f, fake.shape[-1]))  # not the aligned chunks
    with pytest.raises(ConfigError, match="loss.classification_windows = 'shifted' applies to train.algorithm"):
        Config.from_toml("paper", ["loss.classification_windows='shifted'"])
    with pytest.raises(ConfigError, match="loss.classification_windows must be 'aligned' or 'shifted', got 'x'"):
        Config.from_toml("improved", ["loss.classification_windows='x'"])
    with pytest.raises(ConfigError, match="up to model.future - 1 .24. frames into the seed, which has model.prior"):
        Config.from_toml("improved", ["loss.classification_windows='shifted'", "model.prior=10"])


def test_options_of_a_network_the_run_does_not_build_are_refused_not_ignored():
    # the sequence critic exists only for train.algorithm 'rollout': the paper's trainer has its own critic
    with pytest.raises(ConfigError, match="model.critic_projection applies to the sequence critic"):
        Config.from_toml("paper", ["model.critic_projection=true"])
    with pytest.raises(ConfigError, match="model.critic_projection applies to the sequence critic"):
        Config.from_toml("lstm", ["model.critic_projection=true", "train.algorithm='rollout'"])
    assert Config.from_toml(
        "paper", ["model.critic_projection=true", "train.algorithm='rollout'"]
    ).model.critic_projection
    for name in ("critic_spread", "critic_global"):
        with pytest.raises(ConfigError, match=f"model.{name} applies to the sequence critic"):
            Config.from_toml("paper", [f"model.{name}=true"])
    for setting in (
        "model.step_bound=0.5",
        "model.smoothing=2",
        "model.seam_ramp=3",
        "model.detail=2",
        "model.context=5",
    ):
        for preset in ("paper", "lstm", "quickstart"):
            with pytest.raises(ConfigError, match=f"{setting.split('=')[0]} applies to the kinematic generator only"):
                Config.from_toml(preset, [setting])
        assert Config.from_toml("improved", [setting])  # the generator that reads it


def test_weight_average_update_count_and_decay_for_n_generator_1_to_11():
    for n_generator in range(1, 12):
        counts = [average_updates(i, n_generator, g) for i in range(3) for g in range(n_generator)]
        assert counts == list(range(1, 3 * n_generator + 1)), n_generator
        assert all(0.0 < min(0.999, (1.0 + n) / (10.0 + n)) <= 0.999 for n in counts)


@pytest.mark.parametrize("warmup", [2.0, 3.0, 10.0])
def test_the_weight_averages_warm_up_weights_each_update_as_documented(prepared, warmup):
    config = Config.from_toml("smoke", ["train.ema=0.999", f"train.ema_warmup={warmup}"])
    trainer = _session(config, prepared, Context(rank=0, world=1, device=torch.device("cpu"))).trainer
    generator, average = trainer.networks["generator"], trainer.average
    with torch.no_grad():
        for p in [*generator.parameters(), *average.parameters()]:
            p.fill_(0.0)  # the start: 0; update k sets every weight to k
        steps = 6
        for k in range(1, steps + 1):
            for p in generator.parameters():
                p.fill_(float(k))
            trainer._update_average(k)
    n = np.arange(1, steps + 1)
    if warmup == 2.0:  # a running mean in which the start counts twice
        expected = n.sum() / (steps + 2)
    elif warmup == 3.0:  # update k weighs 2 (k + 2) / ((n + 2) (n + 3))
        expected = (2 * (n + 2) * n).sum() / ((steps + 2) * (steps + 3))
    else:
        expected = 0.0
        for k in n:
            expected = (1 + k) / (10 + k) * expected + (1 - (1 + k) / (10 + k)) * k
    assert all(torch.allclose(p, torch.full_like(p, expected)) for p in average.parameters())
    with pytest.raises(ConfigError, match="train.ema_warmup must be more than 1"):
        Config.from_toml("smoke", ["train.ema_warmup=1"])


def test_the_trainer_passes_those_counts_to_the_average(prepared):
    config = Config.from_toml("smoke", ["train.n_generator=3", "train.ema=0.999", "train.n_critic=1"])
    trainer = _session(config, prepared, Context(rank=0, world=1, device=torch.device("cpu"))).trainer
    seen = []
    original = trainer._update_average
    trainer._update_average = lambda updates: (seen.append(updates), original(updates))
    for iteration in range(2):
        trainer.generator_step(iteration, False)
    assert seen == [1, 2, 3, 4, 5, 6]


def test_the_weight_average_is_the_warmed_up_exponential_average_of_every_update(prepared):
    """Recomputed by hand from the generator's weights after each of its updates."""
    config = Config.from_toml("smoke", ["train.n_generator=2", "train.ema=0.9", "train.n_critic=1"])
    trainer = _session(config, prepared, Context(rank=0, world=1, device=torch.device("cpu"))).trainer
    expected = {k: v.clone().double() for k, v in trainer.average.state_dict().items()}  # the initial weights
    original = trainer._update_average

    def update(updates):
        original(updates)
        decay = min(0.9, (1.0 + updates) / (10.0 + updates))
        for k, v in trainer.networks["generator"].state_dict().items():
            expected[k] = decay * expected[k] + (1 - decay) * v.double() if v.is_floating_point() else v.double()

    trainer._update_average = update
    for iteration in range(4):
        trainer.generator_step(iteration, False)
    for k, v in trainer.average.state_dict().items():
        torch.testing.assert_close(v.double(), expected[k], rtol=1e-5, atol=1e-6, msg=k)
    raw = trainer.networks["generator"].state_dict()
    assert any(not torch.allclose(raw[k], v) for k, v in trainer.average.state_dict().items())


def test_config_validation_names_the_key():
    with pytest.raises(ConfigError, match="model.kind"):
        Config.from_toml("smoke", ["model.kind='x'"])
    with pytest.raises(ConfigError, match="train.algorithm"):
        Config.from_toml("smoke", ["train.algorithm='fast'"])
    with pytest.raises(ConfigError, match="model.hidden"):
        Config.from_toml("smoke", ["model.hidden=0"])
    with pytest.raises(ConfigError, match="train.replay"):
        Config.from_toml("improved", ["train.replay=2.0"])
    with pytest.raises(ConfigError, match="model.detail must not be negative"):
        Config.from_toml("improved", ["model.detail=-1"])
    for bound in ("0.0", "0.6"):
        with pytest.raises(ConfigError, match="model.detail_bound"):
            Config.from_toml("improved", [f"model.detail_bound={bound}"])


def test_rollout_training_generates_exact_bones_and_resumes(prepared, tmp_path):
    config = Config.from_toml("improved", ["train.iterations=4", "train.mirror=0.5", *SMALL])
    run = train(config, prepared, tmp_path, progress=False)
    payload = load_checkpoint(latest_checkpoint(run))
    assert payload["kind"] == "rollout"
    assert payload["trainer"]["replay"]["seeds"].shape[1:] == (25, 45)
    motion = Synthesizer.from_run(run).sample(action="knock", seconds=10.0, count=2, seed=3)[0]
    lengths = bone_lengths(motion.positions.astype(np.float64), BML15.bones)
    seed_lengths = lengths[:25].mean(axis=0)
    assert np.abs(lengths[25:] / seed_lengths - 1).max() < 1e-3
    resumed = resume(run, iterations=6, progress=False)
    assert load_checkpoint(latest_checkpoint(resumed))["step"] == 6


def test_time_budget_stops_training_with_a_checkpoint(prepared, tmp_path):
    config = Config.from_toml(
        "smoke", ["train.iterations=100000", "train.max_seconds=1.0", "train.checkpoint_every=100000"]
    )
    run = train(config, prepared, tmp_path, progress=False)
    payload = load_checkpoint(latest_checkpoint(run))
    assert 1 <= payload["step"] < 100000
    assert payload["trainer"]["elapsed"] >= 1.0


def test_rollout_training_refuses_windows_too_short(prepared, tmp_path):
    config = Config.from_toml("improved", ["train.iterations=2", "train.rollout_chunks=5", *SMALL])
    with pytest.raises(ConfigError, match="exceed the prepared windows"):
        train(config, prepared, tmp_path, progress=False)


def test_plain_progress_prints_about_every_five_percent_of_iterations_or_time():
    import io

    from motionsynth.training.run import PlainProgress

    out = io.StringIO()
    progress = PlainProgress("training x", 1000, 0.0, out)
    for step in range(1, 1001):
        progress.update(step, step * 0.01, step == 1000)
    lines = out.getvalue().splitlines()
    assert 20 <= len(lines) <= 22 and "100% (iteration 1000)" in lines[-1]
    assert "about 5 s to go" in next(line for line in lines if " 50%" in line)
    out = io.StringIO()
    progress = PlainProgress("training y", 10**6, 10.0, out)  # a time budget ends first
    for step in range(1, 101):
        progress.update(step, step * 0.1, step == 100)
    assert 20 <= len(out.getvalue().splitlines()) <= 22


def test_mirroring_swaps_sides_and_twice_gives_the_motion_back(prepared):
    config = Config.from_toml("improved", ["train.mirror=1.0", *SMALL])
    trainer = _session(config, prepared, Context(rank=0, world=1, device=torch.device("cpu"))).trainer
    prior, future, _ = trainer._batch()
    frames = torch.cat([prior, future], 1)
    once = trainer._mirrored(frames)
    assert torch.allclose(trainer._mirrored(once), frames, atol=1e-4)
    metres, mirrored = trainer._metres(frames), trainer._metres(once)
    left, right = BML15.index("left_wrist"), BML15.index("right_wrist")
    assert torch.allclose(mirrored[..., left, 1], -metres[..., right, 1], atol=1e-4)


def test_seam_ramp_starts_every_chunk_at_the_seeds_velocity_and_leaves_later_frames_alone():
    seed = torch.randn(3, 25, 45) * 0.3

    g, plain = _continued(seed, 7, 0.5, smoothing=2.0, step_bound=0.5, seam_ramp=0)
    ramp_g, ramped = _continued(seed, 7, 0.5, smoothing=2.0, step_bound=0.5, seam_ramp=8)
    joints = seed.view(3, 25, 15, 3)
    pelvis = g.root
    assert torch.allclose(ramped[:, 0, pelvis], 2 * joints[:, -1, pelvis] - joints[:, -2, pelvis], atol=1e-5)
    units = g.bone_vectors(joints[:, -2:]) / g.bone_vectors(joints[:, -2:]).norm(dim=-1, keepdim=True)
    first = g.bone_vectors(ramped[:, :1])[:, 0]
    expected = 2 * units[:, 1] - units[:, 0]
    cos = (first * expected).sum(-1) / (first.norm(dim=-1) * expected.norm(dim=-1))
    assert float(cos.min()) > 1 - 1e-5  # each bone turns on at the seed's last rate
    plain_jump = (plain[:, 0] - (2 * joints[:, -1] - joints[:, -2])).norm(dim=-1).mean()
    assert plain_jump > 0.05  # without the ramp the same weights start the chunk with a jump
    assert torch.allclose(ramped[:, 8:], plain[:, 8:])  # past the ramp the output is the decoder's own
    assert g.unramped_first == []  # nothing to record without the ramp
    (recorded,) = ramp_g.unramped_first  # the first frame the decoder itself produced
    torch.testing.assert_close(recorded, plain[:, 0].flatten(1))
    with pytest.raises(ConfigError, match="model.seam_ramp"):
        ModelConfig(kind="kinematic", seam_ramp=26)


def test_with_a_seam_ramp_the_blend_term_judges_the_decoders_own_first_frames(prepared):
    """The ramp makes the first frame of every chunk after a generated seed the seed's velocity
    step, so the blend term on the output would vanish; it judges the unramped frames instead."""
    config = Config.from_toml("improved", ["model.seam_ramp=8", "train.replay=1.0", *SMALL])
    trainer = _session(config, prepared, Context(rank=0, world=1, device=torch.device("cpu"))).trainer
    generator = trainer.networks["generator"]
    with torch.no_grad():  # far from the initial 'hold the pose'
        generator.decoder_out[-1].weight.normal_(0, 0.02)
    trainer.generator_step(0, False)  # fills the replay memory with the ends of generated rollouts
    totals = trainer.generator_step(1, False)  # every seed generated, so every seam is one the ramp makes
    assert generator.unramped_first is None  # recording stops with the step
    seeds, control = trainer.replay_seeds, trainer.replay_controls
    with torch.no_grad():
        generator.unramped_first = []
        fake = trainer._rollout(trainer.rollout, seeds, control)
        frames, generator.unramped_first = generator.unramped_first, None
        on_output, on_decoder = float(trainer._blend(seeds, fake)), float(trainer._blend(seeds, fake, frames))
    assert len(frames) == 4  # one per chunk
    assert on_decoder > 1000 * on_output  # exact seams up to the renormalisation of the directions
    assert totals["generator/blend"] > 1000 * on_output  # the step judged the decoder's departures


def test_replay_from_and_until_keep_real_seeds_outside_their_shares_of_training(prepared):
    config = Config.from_toml(
        "improved",
        [
            "train.replay=1.0",
            "train.replay_from=0.5",
            "train.replay_until=0.8",
            "train.iterations=10",
            "train.max_seconds=100",
            *SMALL,
        ],
    )
    trainer = _session(config, prepared, Context(rank=0, world=1, device=torch.device("cpu"))).trainer
    prior, _, control = trainer._real()
    end = prior[:1].flip(1).expand_as(prior)  # every earlier rollout ended in the first seed played backwards
    trainer._remember(end.repeat(1, 4, 1), control, torch.zeros(len(end), dtype=torch.long))
    assert torch.equal(trainer._seeds(prior, control, 4)[0], prior)  # 40 % of the iterations, no time spent
    assert torch.equal(trainer._seeds(prior, control, 5)[0], end)  # half: every seed replayed
    assert torch.equal(trainer._seeds(prior, control, 7)[0], end)
    assert torch.equal(trainer._seeds(prior, control, 8)[0], prior)  # 80 %: real seeds to the end
    trainer.elapsed = 60.0  # 60 % of max_seconds: replayed, however few the iterations
    assert torch.equal(trainer._seeds(prior, control, 0)[0], end)
    trainer.elapsed = 85.0
    assert torch.equal(trainer._seeds(prior, control, 0)[0], prior)
    with pytest.raises(ConfigError, match="train.replay_from must be in"):
        Config.from_toml("improved", ["train.replay_from=1.5"])
    with pytest.raises(ConfigError, match=r"train.replay_until \(0.5\) must be more than train.replay_from \(0.5\)"):
        Config.from_toml("improved", ["train.replay_from=0.5", "train.replay_until=0.5"])


def test_replay_depth_draws_seeds_in_proportion_to_their_depth_under_its_cap(prepared):
    def trainer(*settings):
        config = Config.from_toml("improved", ["train.replay=1.0", *settings, *SMALL, *ONE_UPDATE])
        return _session(config, prepared, Context(rank=0, world=1, device=torch.device("cpu"))).trainer

    def filled(t):  # three batches of ends, 1, 2 and 3 rollouts deep, each a constant to tell them apart
        prior, _, control = t._real()
        for depth in range(3):
            t._remember(torch.full((len(prior), 100, prior.shape[2]), float(depth + 1)), control,
                        torch.full((len(prior),), depth))  # fmt: skip
        return prior, control

    def draws(t, prior, control):  # (depth its seed's frames say, depth _seeds says) of 200 batches' seeds
        out = [t._seeds(prior, control, 0) for _ in range(200)]
        return torch.cat([s[:, 0, 0] for s, _, _ in out]), torch.cat([d for _, _, d in out])

    deep = trainer("train.replay_depth=3")
    prior, control = filled(deep)
    assert deep.replay_depths.tolist() == [3] * 8 + [2] * 8 + [1] * 8  # newest first
    shown, depth = draws(deep, prior, control)
    assert torch.equal(shown.long(), depth)  # each seed comes with its own end's depth
    assert set(depth.tolist()) == {1, 2}  # none 3 deep: the cap
    assert float((depth == 2).float().mean()) == pytest.approx(2 / 3, abs=0.04)  # weights 2 : 1
    even = trainer("train.replay_depth=0")
    filled(even)
    _, depth = draws(even, prior, control)
    assert float((depth == 3).float().mean()) == pytest.approx(1 / 3, abs=0.04)  # the even draw
    capped = trainer("train.replay_depth=1")  # every end is 1 or more deep: nothing to replay
    filled(capped)
    seeds, _, depth = capped._seeds(prior, control, 0)
    assert torch.equal(seeds, prior) and not depth.any()
    capped.replay_depths[:] = 0  # a seed is remembered one deeper than it was drawn, through a generator step
    assert capped.generator_step(0, False)["generator/seed_depth"] == 0  # logged: the mean depth of the seeds
    assert capped.replay_depths[:8].tolist() == [1] * 8
    logged = deep.generator_step(0, False)["generator/seed_depth"]
    assert set(deep.replay_depths[:8].tolist()) <= {2, 3} and deep.replay_depths[:8].sum() > 16
    assert logged == float(deep.replay_depths[:8].float().mean()) - 1
    state = deep.state_dict()
    again = trainer("train.replay_depth=3")
    again.load_state_dict(state)
    assert torch.equal(again.replay_depths, deep.replay_depths)
    del state["replay"]["depths"]  # a checkpoint from before the option: its ends count one deep
    again.load_state_dict(state)
    assert again.replay_depths.tolist() == [1] * len(deep.replay_seeds)
    with pytest.raises(ConfigError, match="train.replay_depth must be 0 .* got -1"):
        Config.from_toml("improved", ["train.replay_depth=-1"])
    Config.from_toml("improved", ["train.replay=0.0", "train.replay_depth=9"])  # no replay: nothing to draw, no error
    with pytest.raises(ConfigError, match="train.replay_depth .* got train.algorithm 'paper'"):
        Config.from_toml("paper", ["train.replay_depth=9"])


def test_lr_decay_from_lowers_every_learning_rate_linearly_to_zero_over_the_rest(prepared):
    settings = ["train.lr=0.001", "train.lr_decay_from=0.5", "train.iterations=10", "train.max_seconds=100", *SMALL]
    trainer = _session(Config.from_toml("improved", settings), prepared, Context(0, 1, torch.device("cpu"))).trainer

    def rates():
        return {n: [g["lr"] for g in o.param_groups] for n, o in trainer.optimisers.items()}

    assert set(rates()) >= {"generator", "critic", "classifier"}
    trainer.iteration(4)
    assert all(r == pytest.approx([0.001]) for r in rates().values())  # 40 %: not yet
    trainer.iteration(8)  # 80 % of the iterations: (1 - 0.8) / (1 - 0.5) of the rate
    assert all(r == pytest.approx([0.0004]) for r in rates().values())
    trainer.elapsed = 90.0  # 90 % of max_seconds, further than the iterations
    trainer.iteration(0)
    assert all(r == pytest.approx([0.0002]) for r in rates().values())
    lstm = Config.from_toml("lstm", ["train.lr_decay_from=0.0", "train.iterations=4"])
    supervised = _session(lstm, prepared, Context(0, 1, torch.device("cpu"))).trainer
    supervised.iteration(3)
    assert supervised.optimisers["generator"].param_groups[0]["lr"] == pytest.approx(lstm.train.lr / 4)
    plain = _session(Config.from_toml("improved", SMALL), prepared, Context(0, 1, torch.device("cpu"))).trainer
    plain.iteration(0)
    assert plain.optimisers["generator"].param_groups[0]["lr"] == plain.config.train.lr
    with pytest.raises(ConfigError, match="train.lr_decay_from must be in"):
        Config.from_toml("improved", ["train.lr_decay_from=1.5"])


def test_critic_lr_gives_the_critics_their_own_learning_rate_and_decays_it_with_the_rest(prepared):
    settings = ["train.lr=0.001", "train.critic_lr=0.004", "train.replay_critic=true", "train.lr_decay_from=0.5",
                "train.iterations=10", *SMALL]  # fmt: skip
    trainer = _session(Config.from_toml("improved", settings), prepared, Context(0, 1, torch.device("cpu"))).trainer

    def rates():
        return {n: o.param_groups[0]["lr"] for n, o in trainer.optimisers.items()}

    critics = {"critic": pytest.approx(0.004), "replay_critic": pytest.approx(0.004)}
    assert rates() == {**{n: pytest.approx(0.001) for n in trainer.optimisers}, **critics}
    trainer.iteration(8)  # 80 %: (1 - 0.8) / (1 - 0.5) of each network's own rate
    assert rates() == {
        **{n: pytest.approx(0.0004) for n in trainer.optimisers},
        **{n: pytest.approx(0.0016) for n in critics},
    }
    paper = Config.from_toml("paper", ["train.critic_lr=0.003", "train.iterations=4"])
    paper_critic = _session(paper, prepared, Context(0, 1, torch.device("cpu"))).trainer.optimisers["critic"]
    assert paper_critic.param_groups[0]["lr"] == pytest.approx(0.003)
    plain = Config.from_toml("improved", SMALL)
    assert plain.train.critic_lr == 0 and plain.train.critics_lr == plain.train.lr
    for bad in ("-0.1", "nan"):
        with pytest.raises(ConfigError, match=f"train.critic_lr must be positive, or 0 for train.lr, got {bad}"):
            Config.from_toml("improved", [f"train.critic_lr={bad}"])


def test_replay_critic_judges_the_rollouts_from_replayed_seeds_and_the_critic_the_rest(prepared):
    config = Config.from_toml("improved", ["train.replay_critic=true", "train.replay=1.0", *SMALL])
    trainer = _session(config, prepared, Context(rank=0, world=1, device=torch.device("cpu"))).trainer
    critics = ("critic", "replay_critic")

    def weights():
        return {n: torch.cat([p.detach().flatten() for p in trainer.networks[n].parameters()]) for n in critics}

    def moved(before):
        after = weights()
        return {n for n in critics if not torch.equal(before[n], after[n])}

    before = weights()
    out = trainer.critic_step(0, False)  # no earlier rollouts yet: every seed is real
    assert moved(before) == {"critic"} and "replay_critic/loss" not in out
    prior, future, control = trainer._real()
    # every seed from now on is replayed (train.replay = 1)
    trainer._remember(future, control, torch.zeros(len(future), dtype=torch.long))
    before = weights()
    trainer.optimisers["critic"].zero_grad(set_to_none=True)
    out = trainer.critic_step(1, False)
    assert moved(before) == {"replay_critic"} and "critic/loss" not in out
    assert all(p.grad is None for p in trainer.networks["critic"].parameters())  # not even scored
    half = torch.arange(len(prior)) < len(prior) // 2  # the first half of the seeds replayed
    seeds = torch.where(half[:, None, None], prior.roll(1, dims=0), prior)
    judges = dict(trainer._judges(~half))
    assert torch.equal(judges["critic"], ~half) and torch.equal(judges["replay_critic"], half)
    sequence = torch.cat([seeds, future], 1)
    with torch.no_grad():
        scores = torch.where(
            half, trainer.networks["replay_critic"](sequence, control), trainer.networks["critic"](sequence, control)
        )
        adversarial = float(trainer._adversarial(~half, seeds, future, control))
        one_critic = -float(trainer.networks["critic"](sequence, control).mean())
    assert adversarial == pytest.approx(-float(scores.mean()), rel=1e-5)
    assert adversarial != pytest.approx(one_critic, rel=1e-3)
    with pytest.raises(ConfigError, match="train.replay_critic judges the rollouts from replayed seeds"):
        Config.from_toml("improved", ["train.replay_critic=true", "train.replay=0.0"])
    with pytest.raises(ConfigError, match="train.replay_critic .* got train.algorithm 'paper'"):
        Config.from_toml("paper", ["train.replay_critic=true"])
    plain = _session(Config.from_toml("improved", SMALL), prepared, Context(0, 1, torch.device("cpu"))).trainer
    assert "replay_critic" not in plain.networks and [n for n, _ in plain._judges(~half)] == ["critic"]


def test_critic_seed_frames_shows_the_critic_only_the_seeds_last_frames(prepared):
    def trainer(*settings):
        config = Config.from_toml("improved", [*settings, *SMALL])
        return _session(config, prepared, Context(rank=0, world=1, device=torch.device("cpu"))).trainer

    short, whole = trainer("train.critic_seed_frames=5"), trainer()
    prior, future, control = short._real()
    early, late = prior.clone(), prior.clone()
    early[:, :-5] += 0.5  # the seed changed before its last 5 frames
    late[:, -5:] += 0.5

    def score(t, seeds):
        with torch.no_grad():
            return float(t._adversarial(torch.ones(len(seeds), dtype=torch.bool), seeds, future, control))

    assert score(short, early) == score(short, prior) != score(short, late)
    assert score(whole, early) != score(whole, prior)
    lengths = []
    hook = short.networks["critic"].register_forward_pre_hook(lambda _, args: lengths.append(args[0].shape[1]))
    short.critic_step(0, False)
    hook.remove()
    assert lengths and set(lengths) == {5 + future.shape[1]}
    with pytest.raises(
        ConfigError, match=r"train.critic_seed_frames \(26\) must be at most the seed's model.prior \(25\)"
    ):
        Config.from_toml("improved", ["train.critic_seed_frames=26"])
    with pytest.raises(
        ConfigError, match="train.critic_seed_frames .* needs train.algorithm 'rollout', got train.algorithm 'paper'"
    ):
        Config.from_toml("paper", ["train.critic_seed_frames=5"])
    with pytest.raises(ConfigError, match="train.critic_seed_frames must be -1"):
        Config.from_toml("improved", ["train.critic_seed_frames=-2"])


def test_blend_every_seam_judges_the_seams_between_chunks_too(prepared):
    def blend(seams):
        config = Config.from_toml("improved", [f"loss.blend_seams='{seams}'", "loss.blend_form='velocity'", *SMALL])
        return _session(config, prepared, Context(rank=0, world=1, device=torch.device("cpu"))).trainer._blend

    t = torch.arange(125, dtype=torch.float32)[None, :, None].expand(2, 125, 45)
    steady = 0.01 * t  # constant velocity through every seam
    jumped = steady.clone()
    jumped[:, 75:] += 0.3  # a jump at the third seam (frame 75), none after the real seed
    seeds, fake = jumped[:, :25], jumped[:, 25:]
    assert float(blend("first")(seeds, fake)) < 1e-8  # the paper's single seam misses it
    assert float(blend("every")(steady[:, :25], steady[:, 25:])) < 1e-8
    assert float(blend("every")(seeds, fake)) == pytest.approx(45 * 0.3**2 / 4, rel=1e-4)  # 1 of 4 seams
    with pytest.raises(ConfigError, match="loss.blend_seams"):
        Config.from_toml("improved", ["loss.blend_seams='all'"])


def test_smoothing_by_gives_the_samples_of_each_label_their_own_low_pass():
    seed = torch.randn(4, 25, 45) * 0.3
    noise = torch.randn(4, 4)
    # channel 0 asks for 1 frame, channel 3 for none; channels 1 and 2 keep model.smoothing (2)
    mixed, out = _continued(seed, 11, 0.5, smoothing=2.0, control_smoothing=(1.0, -1.0, -1.0, 0.0))
    parameters = {k: v for k, v in mixed.state_dict().items() if k != "smoothing"}
    with torch.no_grad():
        out = mixed(seed, torch.eye(4), noise)
        for sigma, rows in ((1.0, [0]), (2.0, [1, 2]), (0.0, [3])):
            single = KinematicGenerator(ModelConfig(kind="kinematic", hidden=16, latent=16, noise=4, smoothing=sigma))
            single.load_state_dict(parameters, strict=False)
            assert torch.allclose(out[rows], single(seed, torch.eye(4), noise)[rows], atol=1e-6), sigma
        raw = torch.randn(2, 45, 25)  # a sample with two labels gets the mean of their low-passes
        one, none, default = (mixed._low_pass(raw, torch.eye(4)[[i, i]]) for i in (0, 3, 1))
        half = mixed._low_pass(raw, torch.tensor([[0.5, 0.0, 0.0, 0.5]] * 2))
        assert torch.allclose(half, (one + none) / 2, atol=1e-6) and not torch.allclose(one, none, atol=1e-3)
        assert torch.allclose(mixed._low_pass(raw, torch.tensor([[0.5, 0.5, 0.0, 0.0]] * 2)), one)  # 1, 2 have no say
        assert torch.allclose(mixed._low_pass(raw, torch.zeros(2, 4)), default)


def test_smoothing_by_the_upper_body_leaves_the_legs_and_root_to_model_smoothing():
    seed = torch.randn(2, 25, 45) * 0.3
    noise, control = torch.randn(2, 4), torch.eye(4)[:2]  # sample 0 asks for 1 frame, sample 1 has no say
    upper, _ = _continued(seed, 12, 0.5, smoothing=2.0, control_smoothing=(1.0, -1, -1, -1), smoothing_by_body="upper")
    parameters = {k: v for k, v in upper.state_dict().items() if k != "smoothing"}
    outputs = {}
    with torch.no_grad():
        out = upper(seed, control, noise).view(2, 25, 15, 3)
        for sigma in (1.0, 2.0):
            single = KinematicGenerator(ModelConfig(kind="kinematic", hidden=16, latent=16, noise=4, smoothing=sigma))
            single.load_state_dict(parameters, strict=False)
            outputs[sigma] = single(seed, control, noise).view(2, 25, 15, 3)
    legs = [
        BML15.index(n)
        for n in ("pelvis", "left_hip", "left_knee", "left_ankle", "right_hip", "right_knee", "right_ankle")
    ]
    assert torch.allclose(out[0, :, legs], outputs[2.0][0, :, legs], atol=1e-6)  # legs and root: 2 frames
    assert not torch.allclose(out[0, :, legs], outputs[1.0][0, :, legs], atol=1e-3)

    def directions(x):
        vectors = upper.bone_vectors(x)
        return vectors / vectors.norm(dim=-1, keepdim=True)

    arms = [i for i, (_, child) in enumerate(BML15.bones) if BML15.joint_names[child] in ("left_wrist", "right_elbow")]
    assert torch.allclose(directions(out)[0, :, arms], directions(outputs[1.0])[0, :, arms], atol=1e-5)  # arms: 1 frame
    assert torch.allclose(out[1], outputs[2.0][1], atol=1e-6)  # no say: model.smoothing everywhere
    with pytest.raises(ConfigError, match="model.smoothing_by_body must be 'all' or 'upper'"):
        ModelConfig(kind="kinematic", smoothing_by_body="legs")


def test_smoothing_by_names_labels_of_the_data_and_survives_a_checkpoint(prepared, tmp_path):
    config = Config.from_toml("improved", ["model.smoothing_by=knock=1,lift=0.5", "train.iterations=2", *SMALL])
    fitted, spec, _ = fit_to_data(config, load_prepared(prepared))
    expected = {"knock": 1.0, "lift": 0.5}
    assert fitted.model.control_smoothing == tuple(expected.get(v, -1.0) for v in spec.vocab["action"])
    with pytest.warns(UserWarning, match="no label 'run', so that item is skipped; the labels are: "):
        partly, _, _ = fit_to_data(
            Config.from_toml("improved", ["model.smoothing_by=run=1,knock=1"]), load_prepared(prepared)
        )
    assert partly.model.control_smoothing == tuple(1.0 if v == "knock" else -1.0 for v in spec.vocab["action"])
    for bad in ("knock", "knock=x", "knock=11"):
        with pytest.raises(ConfigError, match="model.smoothing_by items must be label=sigma"):
            Config.from_toml("improved", [f"model.smoothing_by={bad}"])
    with pytest.raises(ConfigError, match="kinematic generator only"):
        Config.from_toml("lstm", ["model.smoothing_by=knock=1"])
    run = train(config, prepared, tmp_path, progress=False)
    synthesizer = Synthesizer.from_run(run)
    assert synthesizer.generator.config.control_smoothing == fitted.model.control_smoothing
    assert synthesizer.generator.smoothing.shape[0] == 3  # the kernels of 2, 1 and 0.5 frames


def _refused_off_the_rollout_trainer_and_when_negative(term):
    """A rollout-trainer loss weight: refused with the paper's trainer, and refused below 0."""
    with pytest.raises(ConfigError, match=f"loss.{term} applies to train.algorithm 'rollout' only"):
        Config.from_toml("paper", [f"loss.{term}=1.0"])
    with pytest.raises(ConfigError, match=f"loss.{term} must not be negative"):
        Config.from_toml("improved", [f"loss.{term}=-1.0"])


def test_speed_term_compares_each_chunks_speed_with_the_real_windows_after_real_seeds_only(prepared):
    config = Config.from_toml("improved", ["loss.speed=1.0", *SMALL])
    trainer = _session(config, prepared, Context(rank=0, world=1, device=torch.device("cpu"))).trainer

    def speed(prior, future, fresh, fake):  # as the generator step calls it
        return trainer._speed(trainer._after_real_seeds(prior, future, fresh, fake), fake)

    prior, future, _ = trainer._real()
    real = torch.ones(len(prior), dtype=torch.bool)  # every seed real
    assert float(speed(prior, future, real, future)) < 1e-6  # the real continuation itself
    busy = future.clone()
    busy[:, 50:75] = future[:, 50:75] + 0.05 * torch.randn_like(future[:, 50:75])  # chunk 3 jitters
    assert float(speed(prior, future, real, busy)) > 0.1
    still = prior[:, -1:].expand_as(future)  # holds the seed's last pose: log speed far below the real one
    assert float(speed(prior, future, real, still)) > 3.0
    assert float(speed(prior, future, ~real, still)) == 0.0  # replayed seeds: no real window to compare with
    half = torch.arange(len(prior)) % 2 == 1  # every other seed replayed
    assert float(speed(prior, future, half, still)) == pytest.approx(
        float(speed(prior[1::2], future[1::2], real[1::2], still[1::2])), rel=1e-5
    )
    assert trainer.generator_step(0, False)["generator/speed"] > 1.0  # an untrained generator holds the pose
    _refused_off_the_rollout_trainer_and_when_negative("speed")


def _contact_setting(prepared, *settings):
    """The rollout trainer's contact term on (prior, future, seeds, fake), the rollouts' controls
    those of the real windows unless given, the seeds real when given as ``prior`` itself and
    replayed otherwise, and the trainer."""
    config = Config.from_toml("improved", ["loss.contact=1.0", *settings, *SMALL])
    trainer = _session(config, prepared, Context(rank=0, world=1, device=torch.device("cpu"))).trainer
    prior, future, control = trainer._real()

    def contact(prior, future, seeds, fake, controls=None):
        fresh = torch.full((len(seeds),), seeds is prior)
        return trainer._contact(prior, future, seeds, fresh, fake, control, control if controls is None else controls)

    return trainer, prior, future, control, contact


def _glide(trainer, future, metres_per_frame):
    """``future`` with every joint gliding forward ``metres_per_frame`` a frame, as normalised frames."""
    slid = trainer._metres(future).clone()
    slid[..., 0] += metres_per_frame * torch.arange(future.shape[1], dtype=future.dtype)[:, None]
    return trainer._normalised(slid)


def test_contact_term_counts_only_ground_sliding_beyond_the_real_windows_after_real_seeds(prepared):
    trainer, prior, future, _, contact = _contact_setting(prepared)
    assert float(contact(prior, future, prior, future)) == 0.0  # the real continuation itself
    metres = trainer._metres(future)
    gliding = float(contact(prior, future, prior, _glide(trainer, future, 0.02)))
    ground = trainer._metres(prior)[:, :, trainer.ankles, 2].amin(dim=(1, 2))
    feet = metres[:, :, trainer.ankles, 2] - ground[:, None, None] < 0.05
    share = float((feet[:, 1:] & feet[:, :-1]).float().mean())  # steps with an ankle on the ground
    assert share > 0.2 and gliding > 0.5 * 2.0 * share  # about 2 cm on every step a foot is down
    lifted = trainer._metres(_glide(trainer, future, 0.02))
    lifted[..., 2] += 1.0  # the same glide a metre up in the air: no foot on the ground
    assert float(contact(prior, future, prior, trainer._normalised(lifted))) == 0.0
    replayed = prior.clone()  # seeds from earlier rollouts: no real window to compare with
    assert float(contact(prior, future, replayed, _glide(trainer, future, 0.02))) == 0.0
    assert "generator/contact" in trainer.generator_step(0, False)
    _refused_off_the_rollout_trainer_and_when_negative("contact")
    with pytest.raises(ConfigError, match="loss.contact_seeds must be 'real' or 'all'"):
        Config.from_toml("improved", ["loss.contact_seeds='some'"])


def test_contact_by_weighs_each_labels_rollouts_by_its_own_weight(prepared):
    trainer, prior, future, control, contact = _contact_setting(
        prepared, "loss.contact=0.5", "loss.contact_by=lift=1.5"
    )
    unweighed, *_, plain = _contact_setting(prepared)
    weights = trainer.config.loss.contact_weights
    assert len(weights) == control.shape[1] and sorted(weights)[-2:] == [-1.0, 1.5]  # lift's channel alone
    lift = control[:, weights.index(1.5)] > 0
    assert 0 < int(lift.sum()) < len(lift)
    slid = _glide(trainer, future, 0.02)

    def mean_of(rows):  # the plain term (weight 1 for every label) on some rollouts only
        real = torch.ones(int(rows.sum()), dtype=torch.bool)
        return float(
            unweighed._contact(prior[rows], future[rows], prior[rows], real, slid[rows], control, control[rows])
        )

    # lift's rollouts at 1.5 / 0.5 = 3 times the others' weight
    expected = (3.0 * int(lift.sum()) * mean_of(lift) + int((~lift).sum()) * mean_of(~lift)) / len(lift)
    assert float(contact(prior, future, prior, slid)) == pytest.approx(expected, rel=1e-5)
    assert float(contact(prior, future, prior, slid)) > 1.2 * float(plain(prior, future, prior, slid))
    unknown = torch.zeros_like(control)  # no label with a weight of its own: loss.contact's
    assert float(contact(prior, future, prior, slid, unknown)) == pytest.approx(
        float(plain(prior, future, prior, slid))
    )
    *_, lift_off = _contact_setting(prepared, "loss.contact=0.5", "loss.contact_by=lift=0")
    assert float(lift_off(prior, future, prior, slid)) == pytest.approx(mean_of(~lift) * int((~lift).sum()) / len(lift))
    with pytest.warns(UserWarning, match="loss.contact_by: this data has no label 'jump'"):
        _contact_setting(prepared, "loss.contact_by=jump=2,lift=3")
    with pytest.raises(ConfigError, match="loss.contact is 0: set loss.contact above 0 too"):
        Config.from_toml("improved", ["loss.contact=0", "loss.contact_by=lift=1"])
    for bad in ("lift", "lift=-1", "lift=nan", "=2", "lift=101"):
        with pytest.raises(ConfigError, match="loss.contact_by items must be label=weight with weight 0-100"):
            Config.from_toml("improved", [f"loss.contact_by={bad}"])


def test_posture_term_holds_each_controls_share_of_bent_frames_after_replayed_seeds_to_the_real_windows(prepared):
    config = Config.from_toml("improved", ["loss.posture=1.0", *SMALL])
    trainer = _session(config, prepared, Context(rank=0, world=1, device=torch.device("cpu"))).trainer
    prior, future, control = trainer._real()

    def posture(seeds, fake, controls=control):  # seeds real when given as prior itself, else replayed
        fresh = torch.full((len(seeds),), seeds is prior)
        return float(trainer._posture(prior, future, seeds, fresh, fake, controls, control))

    replayed = prior.roll(1, dims=0)  # the ends of earlier rollouts, each with its own control
    assert posture(replayed, future.roll(1, dims=0), control.roll(1, dims=0)) < 1e-6  # bends as real ones do
    metres = trainer._metres(future).clone()
    ground = trainer._metres(prior)[:, :, trainer.ankles, 2].amin(dim=(1, 2))
    real_bent = float((metres[:, :, trainer.wrists, 2].amin(dim=2) - ground[:, None] < 0.6).float().mean())
    assert 0.0 < real_bent < 0.5  # the fixture's windows bend now and then
    stooped = metres.clone()
    stooped[:, :, trainer.wrists, 2] = ground[:, None, None]  # every frame bent: the wrists at the ground
    assert posture(prior, trainer._normalised(stooped)) == 0.0  # rollouts from real seeds are not judged
    stooped_gap = posture(replayed, trainer._normalised(stooped).roll(1, dims=0), control.roll(1, dims=0))
    upright = metres.clone()
    upright[:, :, trainer.wrists, 2] = ground[:, None, None] + 1.5  # none bent
    upright_gap = posture(replayed, trainer._normalised(upright).roll(1, dims=0), control.roll(1, dims=0))
    assert stooped_gap > 0.5 and 0.0 < upright_gap < 0.5
    assert stooped_gap + upright_gap == pytest.approx(1.0, abs=0.02)  # (1 - share) + (share - 0) per control
    assert posture(replayed, future, torch.zeros_like(control)) == 0.0  # a control no real window has
    assert "generator/posture" in trainer.generator_step(0, False)
    _refused_off_the_rollout_trainer_and_when_negative("posture")


def test_contact_term_after_all_seeds_holds_replayed_rollouts_to_the_real_windows_of_their_control(prepared):
    trainer, prior, future, control, contact = _contact_setting(prepared, "loss.contact_seeds='all'")
    *_, after_real_seeds = _contact_setting(prepared)
    slid = _glide(trainer, future, 0.02)
    assert float(contact(prior, future, prior, slid)) == pytest.approx(
        float(after_real_seeds(prior, future, prior, slid))
    )  # real seeds alone: as after real seeds only
    replayed = prior.roll(1, dims=0)  # the ends of earlier rollouts, each with its own control
    controls = control.roll(1, dims=0)
    assert float(contact(prior, future, replayed, future.roll(1, dims=0), controls)) < 0.05  # slides as real ones do
    gliding = float(contact(prior, future, replayed, _glide(trainer, future.roll(1, dims=0), 0.02), controls))
    assert gliding > 0.3  # a replayed rollout that glides pays for it
    unknown = torch.zeros_like(control)  # a control none of the batch's real windows has: left out
    assert float(contact(prior, future, replayed, _glide(trainer, future, 0.02), unknown)) == 0.0
    assert trainer.generator_step(0, False)["generator/contact"] >= 0.0


def test_diversity_term_pays_for_ignored_noise_and_pairs_the_generator_batch(prepared):
    x = torch.randn(6, 10, 4)
    z = torch.randn(6, 2, 3)
    assert float(losses.diversity_loss(x, x, z, -z, 0.5)) == 0.0  # same output from other noise
    far = x + 100.0
    assert float(losses.diversity_loss(x, far, z, -z, 0.5)) == pytest.approx(-0.5)  # capped at the bound
    ratio = (x - 0.01 * far).abs().flatten(1).mean(1) / (2 * z).abs().flatten(1).mean(1)
    assert float(losses.diversity_loss(x, 0.01 * far, z, -z, 10.0)) == pytest.approx(-float(ratio.mean()), rel=1e-5)
    config = Config.from_toml("improved", ["loss.diversity=1.0", *SMALL])
    trainer = _session(config, prepared, Context(rank=0, world=1, device=torch.device("cpu"))).trainer
    batch = torch.arange(7.0)[:, None]
    assert trainer._paired(batch)[0].flatten().tolist() == [0, 1, 2, 0, 1, 2, 6]
    seen = []
    rollout = trainer._rollout
    trainer._rollout = lambda rolled, seeds, control, noise=None, keep=None: (
        seen.append((seeds, noise)) or rollout(rolled, seeds, control, noise, keep)
    )
    terms = trainer.generator_step(0, False)
    seeds, noise = seen[0]
    h = len(seeds) // 2
    assert torch.equal(seeds[:h], seeds[h : 2 * h]) and not torch.equal(noise[:h], noise[h : 2 * h])
    assert -config.loss.diversity_bound <= terms["generator/diversity"] < 0.0
    with pytest.raises(ConfigError, match="loss.diversity applies to train.algorithm 'rollout' only"):
        Config.from_toml("paper", ["loss.diversity=1.0"])
    with pytest.raises(ConfigError, match="loss.diversity needs the generator's noise input"):
        Config.from_toml("improved", ["loss.diversity=1.0", "model.noise=0"])
    with pytest.raises(ConfigError, match="loss.diversity_bound must not be negative"):
        Config.from_toml("improved", ["loss.diversity_bound=-1.0"])


def test_posterior_encoder_gives_each_chunk_a_gaussian_and_its_kl_is_that_of_the_formula():
    config = ModelConfig(kind="kinematic", channels=45, control=4, hidden=16, noise=4)
    encoder = PosteriorEncoder(config, chunks=3)
    window, control = torch.randn(5, config.prior + 3 * config.future, 45), torch.eye(4)[[0, 1, 2, 3, 0]]
    mean, log_variance = encoder(window, control)
    assert mean.shape == log_variance.shape == (5, 3, 4)
    changed = window.clone()
    changed[:, config.prior + 2 * config.future + 12] += 1.0  # a frame in the middle of the last chunk
    later, _ = encoder(changed, control)
    moved = (later - mean).detach().abs().mean(dim=(0, 2))  # the layer norm spreads a little to every chunk
    assert float(moved[2]) > 5 * float(moved[:2].max())  # its own chunk's the most
    m, v = torch.tensor([[0.0, 1.0]]), torch.tensor([[0.0, 0.5]])
    expected = 0.5 * (1.0 + 0.5**0 * torch.tensor(0.5).exp() - 1.0 - 0.5)  # the second dimension; the first is 0
    assert float(kl_to_standard_normal(m, v)) == pytest.approx(float(expected))
    assert float(kl_to_standard_normal(torch.zeros(1, 4), torch.zeros(1, 4))) == 0.0
    with pytest.raises(ValueError, match="needs model.noise > 0"):
        PosteriorEncoder(ModelConfig(kind="kinematic", channels=45, control=4, noise=0), chunks=3)


def test_reconstruction_term_rebuilds_real_windows_from_the_posteriors_noise_after_real_seeds(prepared):
    options = ["loss.reconstruction=2.0", "loss.reconstruction_share=1.0", *SMALL, *ONE_UPDATE]
    trainer = _session(Config.from_toml("improved", options), prepared, Context(0, 1, torch.device("cpu"))).trainer
    n, posterior = trainer.config.model.noise, trainer.networks["posterior"]
    with torch.no_grad():  # a posterior whose noise cannot be mistaken for the standard normal's: 50, spread e^-4
        posterior.out.weight.zero_()
        posterior.out.bias.copy_(torch.cat([torch.full((n,), 50.0), torch.full((n,), -8.0)]))
    before = [p.detach().clone() for p in posterior.parameters()]
    prior, future, control = trainer._real()
    replayed = torch.arange(len(prior)) < 3  # three seeds replayed, the rest real
    trainer._real = lambda: (prior, future, control)
    trainer._seeds = lambda p, c, iteration: (
        torch.where(replayed[:, None, None], p.flip(0) + 0.5, p),
        c,
        replayed.long(),
    )
    seen, rollout = [], trainer._rollout
    trainer._rollout = lambda rolled, seeds, c, noise=None, keep=None: (
        seen.append((noise, rollout(rolled, seeds, c, noise, keep))) or (seen[-1][1])
    )
    terms = trainer.generator_step(0, False)
    noise, fake = seen[0][0].detach(), seen[0][1]
    assert torch.allclose(noise[~replayed, :, :n], torch.tensor(50.0), atol=0.2)  # the posterior's, drawn
    assert float(noise[replayed, :, :n].abs().max()) < 10.0  # the standard normal's
    error = (fake[~replayed] - future[~replayed]).detach().abs().mean()  # the real windows of the encoded rollouts only
    assert terms["generator/reconstruction"] == pytest.approx(float(error), rel=1e-5)
    assert terms["generator/kl"] == pytest.approx(
        0.5 * n * (50.0**2 + float(torch.tensor(-8.0).exp()) - 1 + 8), rel=1e-4
    )
    assert any(not torch.equal(a, b) for a, b in zip(before, posterior.parameters()))  # it learns with the generator
    unencoded = Config.from_toml("improved", ["loss.reconstruction=2.0", "loss.reconstruction_share=0.0", *SMALL])
    trainer = _session(unencoded, prepared, Context(0, 1, torch.device("cpu"))).trainer
    assert trainer.generator_step(0, False)["generator/reconstruction"] == 0.0  # no rollout encoded
    _refused_off_the_rollout_trainer_and_when_negative("reconstruction")
    with pytest.raises(ConfigError, match="loss.reconstruction needs the generator's noise input"):
        Config.from_toml("improved", ["loss.reconstruction=1.0", "model.noise=0"])
    with pytest.raises(ConfigError, match=r"loss.reconstruction_share must be within \[0, 1\], got 1.5"):
        Config.from_toml("improved", ["loss.reconstruction_share=1.5"])


def test_learned_prior_draws_each_calls_noise_from_its_seeds_gaussian_and_keeps_given_codes():
    plain, mean, std = _random_generator(seed=3)
    learned, _, _ = _random_generator(seed=3, learned_prior=True)
    learned.load_state_dict(plain.state_dict(), strict=False)  # the same networks, and a prior head
    seed, control, eps = torch.randn(6, 25, 45), torch.eye(4)[[0, 1, 2, 3, 0, 1]], torch.randn(6, 4)
    with torch.no_grad():
        assert torch.allclose(learned(seed, control, eps), plain(seed, control, eps))  # it starts as N(0, I)
        learned.prior_head[-1].bias.copy_(torch.tensor([3.0, -1.0, 0.0, 2.0, *[2 * np.log(2.0)] * 4]))
        moved = learned(seed, control, eps)
        assert torch.allclose(moved, plain(seed, control, torch.tensor([3.0, -1.0, 0.0, 2.0]) + 2.0 * eps), atol=1e-5)
        assert not torch.allclose(moved, plain(seed, control, eps), atol=1e-3)
        learned.given_codes, learned.recorded_priors = torch.tensor([True, False] * 3), []
        kept = learned(seed, control, eps)
        recorded = learned.recorded_priors
    assert torch.allclose(kept[::2], plain(seed, control, eps)[::2], atol=1e-5)  # given codes are used as they are
    assert torch.allclose(kept[1::2], moved[1::2], atol=1e-5)
    assert len(recorded) == 1 and torch.allclose(recorded[0][0], torch.tensor([3.0, -1.0, 0.0, 2.0]).expand(6, 4))
    assert torch.allclose(recorded[0][1], torch.tensor(2 * np.log(2.0), dtype=torch.float32))
    m, v, pm, pv = (
        torch.tensor([[1.0, 0.0]]),
        torch.tensor([[0.5, 0.0]]),
        torch.tensor([[0.0, 2.0]]),
        torch.tensor([[0.0, 1.0]]),
    )
    expected = 0.5 * (np.exp(0.5) + 1.0 - 1.0 - 0.5) + 0.5 * (np.exp(-1.0) + 4.0 / np.e - 1.0 + 1.0)
    assert float(kl_between(m, v, pm, pv)) == pytest.approx(expected, rel=1e-5)
    assert torch.allclose(kl_between(m, v, torch.zeros(1, 2), torch.zeros(1, 2)), kl_to_standard_normal(m, v))
    with pytest.raises(ConfigError, match="model.learned_prior needs model.noise > 0"):
        ModelConfig(kind="kinematic", noise=0, learned_prior=True)
    with pytest.raises(ConfigError, match="model.learned_prior applies to the kinematic generator only"):
        ModelConfig(kind="attention", learned_prior=True)
    with pytest.raises(ConfigError, match="model.learned_prior learns its Gaussian .* needs loss.reconstruction > 0"):
        Config.from_toml("improved", ["model.learned_prior=true", "loss.reconstruction=0.0"])


def test_learned_prior_learns_from_the_kl_of_the_encoded_rollouts_only(prepared):
    options = [
        "model.learned_prior=true",
        "loss.reconstruction=2.0",
        "loss.reconstruction_share=1.0",
        "train.replay=0.0",
    ]
    trainer = _session(Config.from_toml("improved", [*options, *SMALL, *ONE_UPDATE]), prepared,
                       Context(0, 1, torch.device("cpu"))).trainer  # fmt: skip
    generator, posterior = trainer.networks["generator"], trainer.networks["posterior"]
    n = generator.config.noise
    with torch.no_grad():  # the posterior at 1 (spread e^-4), the prior at -1 (spread 1)
        posterior.out.weight.zero_()
        posterior.out.bias.copy_(torch.cat([torch.full((n,), 1.0), torch.full((n,), -4.0)]))
        generator.prior_head[-1].bias.copy_(torch.cat([torch.full((n,), -1.0), torch.zeros(n)]))
    head = [p.detach().clone() for p in generator.prior_head.parameters()]
    terms = trainer.generator_step(0, False)
    expected = float(kl_between(torch.ones(n), torch.full((n,), -4.0), -torch.ones(n), torch.zeros(n)))
    assert terms["generator/kl"] == pytest.approx(expected, rel=1e-4)  # from the prior of every call, not N(0, I)
    assert generator.given_codes is None and generator.recorded_priors is None  # nothing left set
    moved = [not torch.equal(a, b) for a, b in zip(head, generator.prior_head.parameters())]
    assert any(moved)  # the KL moves the head
    fitted = Config.from_toml("improved", [*options, "loss.posterior_prior=standard", *SMALL, *ONE_UPDATE])
    trainer = _session(fitted, prepared, Context(0, 1, torch.device("cpu"))).trainer
    generator, posterior = trainer.networks["generator"], trainer.networks["posterior"]
    with torch.no_grad():
        posterior.out.weight.zero_()
        posterior.out.bias.copy_(torch.cat([torch.full((n,), 1.0), torch.full((n,), -4.0)]))
        generator.prior_head[-1].bias.copy_(torch.cat([torch.full((n,), -1.0), torch.zeros(n)]))
    standard = float(kl_to_standard_normal(torch.ones(n), torch.full((n,), -4.0)))
    # the posterior's KL from the standard normal, and the learned prior's from the posterior beside it
    assert trainer.generator_step(0, False)["generator/kl"] == pytest.approx(standard + expected, rel=1e-4)
    mean, log_variance = torch.randn(3, 4, n, requires_grad=True), torch.randn(3, 4, n, requires_grad=True)
    priors = [(torch.randn(3, n, requires_grad=True), torch.randn(3, n, requires_grad=True)) for _ in range(4)]
    rows = torch.tensor([True, False, True])
    trainer._kl((mean, log_variance), rows, priors).sum().backward()
    alone = [t.detach().clone().requires_grad_() for t in (mean, log_variance)]
    kl_to_standard_normal(*alone)[rows].sum().backward()
    assert torch.allclose(mean.grad, alone[0].grad) and torch.allclose(log_variance.grad, alone[1].grad)  # no pull
    assert priors[0][0].grad is not None and float(priors[0][0].grad.abs().sum()) > 0  # the prior is fitted
    with pytest.raises(ConfigError, match="loss.posterior_prior chooses .* needs model.learned_prior = true"):
        Config.from_toml("improved", ["loss.posterior_prior=standard"])
    with pytest.raises(ConfigError, match="loss.posterior_prior must be 'learned' or 'standard', got 'other'"):
        Config.from_toml("improved", ["model.learned_prior=true", "loss.posterior_prior=other"])
    none_encoded = Config.from_toml("improved", [*options[:2], "loss.reconstruction_share=0.0", *SMALL, *ONE_UPDATE])
    trainer = _session(none_encoded, prepared, Context(0, 1, torch.device("cpu"))).trainer
    generator = trainer.networks["generator"]
    head = [p.detach().clone() for p in generator.prior_head.parameters()]
    trainer.generator_step(0, False)  # the adversarial and other terms alone: the head stays where it was
    assert all(torch.equal(a, b) for a, b in zip(head, generator.prior_head.parameters()))


def test_mmd_is_zero_for_one_set_and_grows_as_the_sets_part():
    torch.manual_seed(0)
    real = torch.randn(40, 6, dtype=torch.float64)
    assert float(losses.mmd(real, real)) == pytest.approx(0.0, abs=1e-12)
    near, far = real + 0.3, real + 3.0
    assert 0.0 < float(losses.mmd(near, real)) < float(losses.mmd(far, real)) <= 6.0
    one = real[:1].expand(40, 6)  # every generated vector at one real one: collapsed, not covering
    assert float(losses.mmd(one, real)) > float(losses.mmd(real[torch.randperm(40)][:20], real))
    x, y = torch.randn(9, 3, dtype=torch.float64), torch.randn(7, 3, dtype=torch.float64)  # by hand, one kernel
    d = torch.cdist(y, y)
    width = 2.0 * d[~torch.eye(7, dtype=torch.bool)].median() ** 2
    k = lambda a, b: torch.exp(-torch.cdist(a, b).square() / width).mean()  # noqa: E731
    assert float(losses.mmd(x, y, scales=(1.0,))) == pytest.approx(float(k(x, x) + k(y, y) - 2 * k(x, y)), rel=1e-9)


def test_coverage_term_asks_each_controls_chunks_to_spread_like_its_real_ones(prepared):
    config = Config.from_toml("improved", ["loss.coverage=1.0", *SMALL])
    trainer = _session(config, prepared, Context(rank=0, world=1, device=torch.device("cpu"))).trainer
    classifier = trainer.networks["classifier"]
    prior, future, control = trainer._real()

    def coverage(fake, controls=control):
        chunks, labels = trainer._chunks(fake, controls)
        with torch.no_grad():
            return float(trainer._coverage(classifier, chunks, labels, future, control))

    assert coverage(future) == pytest.approx(0.0, abs=1e-9)  # the real windows themselves
    still = future[:, :1].expand_as(future).contiguous()  # each window frozen at its first frame
    assert coverage(still) > 0.01
    fake = still.clone().requires_grad_(True)  # the generator learns from it
    chunks, labels = trainer._chunks(fake, control)
    trainer._coverage(classifier, chunks, labels, future, control).backward()
    assert float(fake.grad.abs().sum()) > 0.0
    unknown = torch.zeros_like(control)  # a control none of the batch's real windows has: left out
    assert coverage(still, unknown) == 0.0
    one = control[:1].expand_as(control)  # every rollout labelled as the first window's control
    alone = (control == control[:1]).all(dim=1)
    chunks, _ = trainer._chunks(still, one)
    with torch.no_grad():
        theirs = classifier.embed(trainer._chunks(future[alone], control[alone])[0])
        expected = losses.mmd(classifier.embed(chunks), theirs)
    assert coverage(still, one) == pytest.approx(float(expected), rel=1e-5)
    assert trainer.generator_step(0, False)["generator/coverage"] > 0.0
    _refused_off_the_rollout_trainer_and_when_negative("coverage")


def test_phase_term_asks_each_controls_speed_to_be_the_same_at_every_frame_of_the_chunk(prepared):
    config = Config.from_toml("improved", ["loss.phase=1.0", "loss.phase_of='position'", *SMALL])
    trainer = _session(config, prepared, Context(rank=0, world=1, device=torch.device("cpu"))).trainer
    prior, _, control = trainer._real()
    f, chunks = config.model.future, config.train.rollout_chunks
    last = trainer._metres(prior[:, -1:])  # (B, 1, J, 3)

    def moved(step):  # (chunks x f,) metres per frame along x, the first the seam's step -> normalised rollout
        along = torch.cumsum(step, 0)[None, :, None, None] * torch.tensor([1.0, 0.0, 0.0])
        return trainer._normalised(last + along)

    def phase(fake, controls=control):
        return float(trainer._phase(prior, fake, controls))

    assert phase(moved(torch.full((chunks * f,), 0.02))) < 1e-6  # the same speed at every frame, the seam's too
    assert (
        phase(moved(torch.full((chunks * f,), 0.02) * (1 + (torch.arange(chunks * f) < f)))) < 1e-6
    )  # later chunks slower
    pulse = torch.zeros(chunks * f)
    pulse[12::f] = 0.02  # moving at the 13th frame of every chunk only

    def expected(moving):  # the mean square of the log of each frame's speed (+ 1e-4) over their mean
        profile = torch.where(moving, 0.02 + 1e-4, 1e-4 + 1e-6)  # a still joint's step counts as 1e-6
        return float((profile.log() - profile.mean().log()).square().mean())

    assert phase(moved(pulse)) == pytest.approx(expected(torch.arange(f) == 12), rel=1e-3)
    seam = 0.02 * (torch.arange(chunks * f) % f != 0)  # stopping at every seam: a ratio, as costly as a rush
    assert phase(moved(seam)) == pytest.approx(expected(torch.arange(f) != 0), rel=1e-3)
    # per control: the pulsed rollouts of one control do not lean on the flat ones of another
    one = (control == control[:1]).all(dim=1)
    mixed = torch.where(one[:, None, None], moved(pulse), moved(torch.full((chunks * f,), 0.02)))
    assert phase(mixed) == pytest.approx(expected(torch.arange(f) == 12) / len(control.unique(dim=0)), rel=1e-3)
    assert trainer.generator_step(0, False)["generator/phase"] > 0.0
    _refused_off_the_rollout_trainer_and_when_negative("phase")


def test_phase_term_on_named_labels_judges_only_their_controls(prepared):
    def trainer_for(*settings):
        config = Config.from_toml("improved", ["loss.phase=1.0", "loss.phase_of='position'", *settings, *SMALL])
        return _session(config, prepared, Context(rank=0, world=1, device=torch.device("cpu"))).trainer

    everyone, on_knock = trainer_for(), trainer_for("loss.phase_on=['knock']")
    knock = on_knock.config.loss.phase_channels
    assert len(knock) == 1 and everyone.config.loss.phase_channels == ()
    reread = Config.from_dict(json.loads(on_knock.config.to_json()))  # as a run's config.json reads back
    assert reread == on_knock.config
    prior, _, control = on_knock._real()
    control = control.clone()
    control[: len(control) // 2] = 0.0
    control[: len(control) // 2, knock[0]] = 1.0  # half the batch knocks, whatever the sampler drew
    knocks = control[:, knock[0]] > 0
    f, chunks = on_knock.config.model.future, on_knock.config.train.rollout_chunks
    last = on_knock._metres(prior[:, -1:])
    pulse = torch.zeros(chunks * f)
    pulse[12::f] = 0.02  # moving at the 13th frame of every chunk only
    flat = torch.full((chunks * f,), 0.02)

    def moved(step):
        return on_knock._normalised(last + torch.cumsum(step, 0)[None, :, None, None] * torch.tensor([1.0, 0.0, 0.0]))

    knocks_pulse = torch.where(knocks[:, None, None], moved(pulse), moved(flat))
    others_pulse = torch.where(knocks[:, None, None], moved(flat), moved(pulse))
    alone = float(on_knock._phase(prior, moved(pulse), control))  # the knocks' pulse, judged alone
    assert alone > 0.1
    assert float(on_knock._phase(prior, knocks_pulse, control)) == pytest.approx(alone, rel=1e-6)
    assert float(on_knock._phase(prior, others_pulse, control)) < 1e-9  # the other actions' pulses are not judged
    assert float(everyone._phase(prior, others_pulse, control)) > 0.0  # without phase_on they are
    assert float(on_knock._phase(prior, moved(pulse), control[~knocks])) == 0.0  # no knock in the batch
    with pytest.warns(UserWarning, match="loss.phase_on: this data has no label 'dance'"):
        trainer_for("loss.phase_on=['dance']")
    with pytest.raises(ConfigError, match="loss.phase_on names the labels the phase term judges"):
        Config.from_toml("improved", ["loss.phase_on=['knock']"])


def test_phase_term_of_joint_angles_reads_the_scoreboards_angles(prepared):
    config = Config.from_toml("improved", ["loss.phase=1.0", *SMALL])  # of joint angles by default
    session = _session(config, prepared, Context(rank=0, world=1, device=torch.device("cpu")))
    trainer, f = session.trainer, config.model.future
    prior, future, control = trainer._real()
    angles = np.radians(joint_angles(trainer._metres(torch.cat([prior[:, -1:], future], 1)).numpy(),
                                             session.data.skeleton))  # fmt: skip
    steps = np.abs(np.diff(angles, axis=1)).mean(axis=-1)  # (B, chunks x f), the seam's step first
    by_phase = steps.reshape(len(steps), -1, f).mean(axis=1)
    keys = control.numpy()
    expected = np.mean([
        np.mean((np.log(p) - np.log(p.mean())) ** 2)
        for p in (by_phase[(keys == key).all(axis=1)].mean(axis=0) + 1e-4 for key in np.unique(keys, axis=0))
    ])  # fmt: skip
    assert float(trainer._phase(prior, future, control)) == pytest.approx(float(expected), rel=1e-3)
    of_positions = Config.from_toml("improved", ["loss.phase=1.0", "loss.phase_of='position'", *SMALL])
    positional = _session(of_positions, prepared, trainer.context)
    assert float(positional.trainer._phase(prior, future, control)) != pytest.approx(float(expected), rel=0.1)
    with pytest.raises(ConfigError, match="loss.phase_of must be 'position' or 'angle', got 'x'"):
        Config.from_toml("improved", ["loss.phase_of='x'"])


def test_spectrum_distance_is_the_scoreboards_npss():
    clips, others = torch.randn(7, 100, 6, dtype=torch.float64), torch.randn(5, 100, 6, dtype=torch.float64)
    others[..., :3] = others[..., :3].cumsum(dim=1)  # slow drifts on half of the dimensions: another spectrum
    ours = losses.spectrum_distance(losses.power_spectrum(clips), losses.power_spectrum(others))
    assert float(ours) == pytest.approx(quality.npss(clips.numpy(), others.numpy()), rel=1e-9)
    assert float(ours) > 1.0
    assert float(losses.spectrum_distance(losses.power_spectrum(clips), losses.power_spectrum(clips))) == 0.0


def test_spectrum_term_holds_each_controls_rollouts_to_its_real_windows_after_any_seed(prepared):
    config = Config.from_toml("improved", ["loss.spectrum=1.0", *SMALL])
    trainer = _session(config, prepared, Context(rank=0, world=1, device=torch.device("cpu"))).trainer
    prior, future, control = trainer._real()

    def spectrum(fake, controls=control):
        return float(trainer._spectrum(fake, future, controls, control))

    assert spectrum(future) == 0.0  # the real windows themselves
    jitter = future + 0.3 * torch.randn_like(future)  # high frequencies the real windows lack
    assert spectrum(jitter) > 0.05
    doubled = trainer._normalised(trainer._metres(future) * 2.0)
    assert spectrum(doubled) < 1e-4  # the spectrum's shape, not its power
    unknown = torch.zeros_like(control)  # a control none of the batch's real windows has: left out
    assert spectrum(jitter, unknown) == 0.0
    one = control[:1].expand_as(control)  # every rollout of the first window's control
    alone = (control == control[:1]).all(dim=1)
    expected = losses.spectrum_distance(
        losses.power_spectrum(trainer._metres(jitter).flatten(2)),
        losses.power_spectrum(trainer._metres(future[alone]).flatten(2)),
    )
    assert spectrum(jitter, one) == pytest.approx(float(expected), rel=1e-5)
    assert trainer.generator_step(0, False)["generator/spectrum"] > 0.0
    _refused_off_the_rollout_trainer_and_when_negative("spectrum")
