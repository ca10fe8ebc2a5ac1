import numpy as np
import pytest

from motionsynth.evaluation import metrics

BONES = [(0, 1)]


def test_bone_length_error_known_answer():
    generated = np.zeros((1, 2, 2, 3))
    generated[0, 0, 1] = [1.1, 0, 0]  # 10 % long
    generated[0, 1, 1] = [0, 0.8, 0]  # 20 % short
    assert metrics.bone_length_error(generated, np.array([[1.0]]), BONES) == pytest.approx(0.15)


def test_seam_jump_frame_steps_and_spread():
    seed = np.zeros((1, 3, 2, 3))
    generated = np.zeros((1, 4, 2, 3))
    generated[0, :, :, 0] = np.arange(4)[:, None] * 0.5 + 1.0  # starts 1 m away, then 0.5 m steps
    assert metrics.seam_jump(seed, generated)[0] == pytest.approx(1.0)
    np.testing.assert_allclose(metrics.frame_steps(generated)[0], [0.5, 0.5, 0.5])
    assert metrics.temporal_spread(generated) == pytest.approx(np.std([1.0, 1.5, 2.0, 2.5]))
    assert metrics.temporal_spread(np.ones((2, 5, 3, 3))) == 0.0
