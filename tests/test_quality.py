"""Known answers for the scoreboard's measures (evaluation/quality.py)."""

import numpy as np
import pytest

from motionsynth.core.skeleton import BML15
from motionsynth.evaluation import quality


def test_pairs_without_replacement_never_reuse_an_item(rng):
    a, b = quality.pairs_without_replacement(50, 20, rng)
    assert len(a) == len(b) == 20
    assert len(set(a.tolist()) | set(b.tolist())) == 40
    a, b = quality.pairs_without_replacement(7, 20, rng)  # too few items: as many pairs as fit
    assert len(a) == 3


def test_diversity_has_no_self_pairs(rng):
    features = np.array([[0.0, 0.0], [3.0, 4.0]])
    assert quality.diversity(features, 200, rng) == pytest.approx(5.0)  # with replacement this would be < 5
    labels = np.array([0, 0, 1, 1])
    four = np.array([[0.0], [2.0], [10.0], [16.0]])
    assert quality.multimodality(four, labels, 20, rng) == pytest.approx((2.0 + 6.0) / 2)


def test_split_fid_compares_equal_sizes_and_sees_a_shift(rng):
    real = rng.normal(size=(400, 4))
    model, floor, size = quality.split_fid(real.copy(), real, rng)
    assert size == 200 and model == pytest.approx(floor)  # generated == real: the same comparison as the floor
    shifted, floor2, _ = quality.split_fid(real + 2.0, real, np.random.default_rng(1))
    assert shifted > 10 * floor2 and shifted == pytest.approx(16.0, rel=0.25)


def _feet(frames: int, speed: float, height: float, fps: float = 30.0) -> np.ndarray:
    p = np.zeros((1, frames, 15, 3))
    p[..., 2] = 1.0
    for ankle in (BML15.index("left_ankle"), BML15.index("right_ankle")):
        p[0, :, ankle, 2] = height
        p[0, :, ankle, 0] = np.arange(frames) * speed / fps
    return p


def test_skating_ratio_planted_sliding_and_lifted_feet():
    ground = np.zeros(1)
    assert quality.skating_ratio(_feet(30, 0.0, 0.02), 30.0, BML15, ground) == 0.0
    assert quality.skating_ratio(_feet(30, 1.0, 0.02), 30.0, BML15, ground) == 1.0
    assert quality.skating_ratio(_feet(30, 1.0, 0.20), 30.0, BML15, ground) == 0.0  # moving, but in the air
    assert quality.skating_ratio(_feet(30, 0.4, 0.02), 30.0, BML15, ground) == 0.0  # below 0.5 m/s


def test_npss_is_zero_for_the_same_spectrum_and_grows_with_frequency_change():
    t = np.arange(100) / 30.0
    slow = np.stack([np.sin(2 * np.pi * 1.0 * t + phase) for phase in np.linspace(0, 3, 8)])[..., None]
    fast = np.stack([np.sin(2 * np.pi * 4.0 * t + phase) for phase in np.linspace(0, 3, 8)])[..., None]
    assert quality.npss(slow, slow[::-1]) == pytest.approx(0.0, abs=1e-9)  # phase does not matter
    assert quality.npss(fast, slow) > 5.0


def test_npss_ratio_interval_spreads_over_the_draw_of_rollouts_and_sees_a_drift():
    random = np.random.default_rng(0)
    t = np.arange(100) / 30.0

    def waves(hz, n):  # (n, 100, 2) sines of random phase, a little noise
        phase = random.uniform(0, 6.3, (n, 1, 2))
        return np.sin(2 * np.pi * hz * t[None, :, None] + phase) + 0.05 * random.standard_normal((n, 100, 2))

    def interval(early, late, real, rollouts, **options):  # from clips, as the scoreboard's spectra
        spectra = quality.clip_spectra(early), quality.clip_spectra(late), quality.power_spectrum(real)
        return quality.npss_ratio_interval(*spectra, rollouts, **options)

    real, early = waves(1.0, 200), waves(1.5, 16)
    same = interval(early, waves(1.5, 16), real, 16)
    assert same[0] < 1.0 < same[1]  # late as early: the ratio's interval holds 1
    low, high = interval(early, waves(3.0, 16), real, 16)
    assert 1.5 < low < high  # the late spectrum has drifted further from the real one
    two = np.concatenate([early, waves(1.5, 16)])  # two segments per rollout: rollout i at rows i and 16 + i
    assert interval(two, np.concatenate([waves(3.0, 16)] * 2), real, 16)[0] > 1.5
    assert interval(early, waves(3.0, 16), real, 16, seed=1) != (low, high)


def test_seam_ratio_is_one_for_constant_velocity_and_sees_a_jump():
    p = np.zeros((2, 125, 15, 3))
    p[..., 0] = np.arange(125)[None, :, None] * 0.01
    assert quality.seam_ratio(p, 25, 25, 0.01) == pytest.approx(1.0)
    p[:, 50:, :, 0] += 0.05  # one seam of four jumps by 5 extra steps
    assert quality.seam_ratio(p, 25, 25, 0.01) == pytest.approx((1 + 6 + 1 + 1) / 4)


def test_chunk_locked_share_sees_a_pattern_every_chunk_repeats(rng):
    t = np.arange(400)
    slow = np.sin(2 * np.pi * t / 170)[None, :, None].repeat(3, 0).repeat(2, 2)
    locked = np.sin(2 * np.pi * t / 25)[None, :, None].repeat(3, 0).repeat(2, 2)
    assert quality.chunk_locked_share(locked, 25, 4) == pytest.approx(1.0)
    assert quality.chunk_locked_share(slow, 25, 4) < 0.1  # slow motion is not locked to the chunk
    assert quality.chunk_locked_share(slow + 0.3 * locked, 25, 4) > 3 * quality.chunk_locked_share(slow, 25, 4)
    assert quality.chunk_locked_share(np.ones((2, 100, 3)), 25, 4) == 0.0  # frozen
    noise = rng.normal(size=(50, 400, 4))
    assert quality.chunk_locked_share(noise, 25, 4) == pytest.approx(0.25, abs=0.02)  # chance: 1 / chunks
    with pytest.raises(ValueError, match="at least 100 frames"):
        quality.chunk_locked_share(noise[:, :99], 25, 4)


def test_bone_error_by_second_and_segments():
    p = np.zeros((1, 60, 15, 3))
    for j, parent in enumerate(BML15.parents):
        if parent >= 0:
            p[0, :, j] = p[0, :, parent] + [0, 0, -0.1]
    reference = np.full((1, len(BML15.bones)), 0.1)
    assert quality.bone_error_by_second(p, reference, BML15.bones, 30.0) == pytest.approx([0.0, 0.0])
    assert quality.bone_error_by_second(p * 1.1, reference, BML15.bones, 30.0) == pytest.approx([0.1, 0.1])
    assert quality.segments(p, 5, 60, 20).shape == (2, 20, 15, 3)


def test_acceleration_and_energy_in_si_units():
    p = np.zeros((1, 31, 15, 3))
    t = np.arange(31) / 30.0
    p[0, :, :, 0] = (0.5 * 2.0 * t**2)[:, None]  # 2 m/s^2 along x
    assert quality.acceleration(p, 30.0) == pytest.approx(2.0)
    q = np.zeros((1, 31, 15, 3))
    q[0, :, :, 1] = (1.5 * t)[:, None]
    assert quality.energy(q, 30.0) == pytest.approx(1.5)


def test_postures_see_a_bend_and_a_lean_and_nothing_in_a_standing_figure():
    names = BML15.joint_names
    stand = np.zeros((1, 10, len(names), 3))
    height = {"head": 1.7, "neck": 1.5, "left_shoulder": 1.45, "right_shoulder": 1.45, "left_elbow": 1.15,
              "right_elbow": 1.15, "left_wrist": 0.85, "right_wrist": 0.85, "pelvis": 1.0}  # fmt: skip
    for name, z in height.items():
        stand[..., names.index(name), 2] = z
    ground = np.zeros(1)
    assert quality.posture_shares(stand, BML15, ground) == (0.0, 0.0)
    bend = stand.copy()
    bend[:, 5, names.index("right_wrist"), 2] = 0.55  # one frame with a wrist 0.55 m above the ground
    assert quality.postures(bend, BML15, ground)["bend"].tolist() == [True]
    assert quality.postures(bend, BML15, ground + 0.1)["bend"].tolist() == [True]
    assert quality.postures(bend, BML15, ground - 0.1)["bend"].tolist() == [False]  # the ground decides
    lean = stand.copy()
    lean[:, 3:6, names.index("neck")] = [0.35, 0.0, 1.35]  # 0.35 m forward over 0.35 m up: 45 degrees
    p = quality.postures(lean, BML15, ground)
    assert p["lean"][0] == pytest.approx(45.0)
    clips = np.concatenate([stand, bend, lean, lean])
    assert quality.posture_shares(clips, BML15, np.zeros(4)) == (0.25, 0.5)
    assert quality.posture_shares(clips[:, :0], BML15, np.zeros(4)) == (None, None)  # no frames


def test_postures_are_none_for_a_skeleton_without_wrists():
    from motionsynth.core.skeleton import Skeleton

    bare = Skeleton("bare", ("pelvis", "neck"), (-1, 0), (0, 1))
    assert quality.postures(np.zeros((2, 5, 2, 3)), bare, np.zeros(2)) is None
    assert quality.posture_shares(np.zeros((2, 5, 2, 3)), bare, np.zeros(2)) == (None, None)
