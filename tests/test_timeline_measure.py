"""evaluation/timeline.py: which frames of a take are judged as each segment's action."""

import numpy as np

from motionsynth.data.preprocess import canonicalise, resample
from motionsynth.data.segment import gait_cycles
from motionsynth.evaluation.timeline import JUDGED_FROM_S, _clip
from tests.helpers import recording


def _take(action: str, fps: float):
    motion = canonicalise(resample(recording(action, "neutral", 0), fps))
    segment = {"action": action, "fps": fps, "start_s": 0.0, "end_s": motion.duration}
    return motion.with_positions(motion.positions, metadata={"timeline": [segment]}), segment


def test_walking_is_judged_on_its_first_whole_gait_cycle_as_real_walks_are_cut():
    take, segment = _take("walk", 100.0)
    clip = _clip(take, segment, window=125, prior=25, cyclic=True)
    later = take.with_positions(take.positions[int(JUDGED_FROM_S * 100) :])
    np.testing.assert_allclose(clip, gait_cycles(later, frames=125)[0].positions[25:], atol=1e-4)
    assert clip.shape == (100, 15, 3)


def test_other_actions_are_judged_on_the_frames_after_the_first_second():
    take, segment = _take("knock", 30.0)
    clip = _clip(take, segment, window=125, prior=25, cyclic=False)
    np.testing.assert_allclose(clip, take.positions[30:130], atol=1e-5)


def test_a_segment_without_a_gait_cycle_is_not_judged_walking():
    take, segment = _take("knock", 30.0)  # arms move, feet stay: no heel strikes
    assert _clip(take, segment, window=125, prior=25, cyclic=True) is None
