"""Timelines: one continuous motion through several actions and affects.

The generator is autoregressive and conditioned chunk by chunk, so a timeline is a control
vector per generator call (boundaries fall on call starts), optionally blended linearly over
``blend_chunks`` calls, each call at its segment's own frame rate (``roll``). With the
``reseed`` transition (the default) each new segment first eases from the take's last pose
into a stored seed of its labels (:func:`transition_frames`), as a motion graph joins clips,
and the generator continues from there: the control alone does not stop a gait the history
is continuing.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import asdict, dataclass

import numpy as np

from motionsynth.core.errors import LabelError
from motionsynth.core.skeleton import Skeleton, bone_lengths, set_bone_lengths

TRANSITIONS = ("reseed", "control")


@dataclass(frozen=True)
class Segment:
    action: str
    seconds: float
    affect: str | None = None

    def labels(self) -> dict[str, str]:
        return {"action": self.action, **({"affect": self.affect} if self.affect else {})}


def parse_timeline(text: str) -> list[Segment]:
    """``"walk:4,knock:3,walk@sad:5"`` -> segments (seconds each; ``action@affect``)."""
    segments = []
    for item in (p.strip() for p in text.split(",")):
        labels, sep, seconds = item.rpartition(":")
        action, _, affect = labels.partition("@")
        try:
            length = float(seconds)
        except ValueError:
            length = float("nan")
        if not sep or not action or not (np.isfinite(length) and length > 0):
            raise LabelError(
                f"timeline item {item!r}: expected action:seconds or action@affect:seconds with seconds > 0, "
                "e.g. 'walk:4,knock:3,walk@sad:5'"
            )
        segments.append(Segment(action.strip(), length, affect.strip() or None))
    return segments


def as_segments(timeline) -> list[Segment]:
    """A timeline given as text, Segments, or (action, seconds[, affect]) tuples."""
    if isinstance(timeline, str):
        return parse_timeline(timeline)
    out = [t if isinstance(t, Segment) else Segment(*t) for t in timeline]
    if not out:
        raise LabelError("a timeline needs at least one segment")
    return out


def at_times(times: np.ndarray, values: np.ndarray, query: np.ndarray) -> np.ndarray:
    """(B, T, C) values at ``times`` (T,) linearly interpolated at ``query`` (Q,) -> (B, Q, C);
    queries outside the times take the nearest end."""
    query = np.clip(query, times[0], times[-1])
    right = np.clip(np.searchsorted(times, query, side="left"), 1, len(times) - 1)
    left = right - 1
    span = np.maximum(times[right] - times[left], 1e-12)
    w = ((query - times[left]) / span)[None, :, None]
    return (1 - w) * values[:, left] + w * values[:, right]


def transition_frames(history: np.ndarray, seeds: np.ndarray, skeleton: Skeleton) -> np.ndarray:
    """(B, P, J, 3) frames that ease from the last pose of ``history`` (B, P, J, 3) into
    ``seeds`` (B, P, J, 3), all in the body frame (pelvis over the origin, facing +X): frame k
    is the last pose blended with the seed's frame k by a smoothstep that reaches the seed at
    the last frame, every frame with the history's mean bone lengths (the seed retargeted, so
    the body keeps its size and the bones stay exact). The last pose is held, not carried on
    by its velocity: carrying a walk's velocity into the blend (kept 0.5 or 0.75 per frame)
    left the generator walking on (docs/generation.md)."""
    history = history.astype(np.float64)
    lengths = bone_lengths(history, skeleton.bones).mean(axis=1)  # (B, S)
    seeds = set_bone_lengths(seeds, skeleton, lengths[:, None])
    t = (np.arange(seeds.shape[1]) + 1) / seeds.shape[1]
    w = (t * t * (3 - 2 * t))[None, :, None, None]
    blended = (1 - w) * history[:, -1:] + w * seeds
    return set_bone_lengths(blended, skeleton, lengths[:, None]).astype(np.float32)


def roll(call, seeds: np.ndarray, seed_fps: float, segments: list[Segment], controls: np.ndarray,
         rates: list[float], prior: int, future: int, blend_chunks: int, out_fps: float,
         reseed: Callable[[int, np.ndarray], np.ndarray] | None = None, context: int = 0,
         ) -> tuple[np.ndarray, list[dict]]:  # fmt: skip
    """A timeline rolled out at each segment's own frame rate, resampled to ``out_fps``.

    The generator learned each action at the frame rate of its training windows (gait cycles
    are time-normalised, about 105 fps; other actions 30 fps), so each call runs at its
    segment's rate: its input is the last ``prior`` frames of the take so far resampled to
    that rate, its ``future`` frames continue at that rate. ``call(history (B, P, C), control
    (B, Y)) -> (B, F, C)`` is one generator call. Segment i starts with the first call after
    the take has covered the segments before it; with ``blend_chunks`` the control moves
    linearly from the previous segment's over that many calls. ``reseed(i, history (B, P, C))
    -> (B, P, C)``, where given, makes the frames that begin segment i > 0 at its rate from the
    take's last ``prior`` frames at that rate (the generator continues from them). A generator
    that reads ``context`` frames before its seed gets up to that many more, as far as the take
    reaches back at that rate. Returns the normalised take
    (B, frames, C) at ``out_fps`` and each segment's start and end (seconds and frames)."""
    if blend_chunks < 0:
        raise LabelError(f"blend_chunks must be 0 or more, got {blend_chunks}")
    times = np.arange(prior) / seed_fps
    values = np.asarray(seeds, np.float32)
    ends = np.cumsum([s.seconds for s in segments])
    if ends[-1] <= times[-1]:
        raise LabelError(f"a timeline must last more than its seed ({times[-1]:.2f} s); got {ends[-1]:g} s")
    starts = []
    for i, (segment, rate) in enumerate(zip(segments, rates, strict=True)):
        starts.append(float(times[-1]) + 1 / rate if i else 0.0)  # its first new frame
        calls = 0
        if i and reseed is not None:
            history = at_times(times, values, times[-1] - np.arange(prior - 1, -1, -1) / rate)
            eased = reseed(i, history.astype(np.float32))
            times = np.concatenate([times, times[-1] + (np.arange(eased.shape[1]) + 1) / rate])
            values = np.concatenate([values, eased], axis=1)
        while times[-1] < ends[i] - 1e-9:
            there = int(np.floor((times[-1] - times[0]) * rate + 1e-6)) + 1  # frames the take reaches back
            frames = max(prior, min(prior + context, there))
            history = at_times(times, values, times[-1] - np.arange(frames - 1, -1, -1) / rate)
            w = (calls + 1) / (blend_chunks + 1) if i and calls < blend_chunks else 1.0
            control = (1 - w) * controls[i - 1] + w * controls[i] if i else controls[i]
            future_frames = call(
                history.astype(np.float32), np.repeat(control[None], len(values), 0).astype(np.float32)
            )
            times = np.concatenate([times, times[-1] + (np.arange(future) + 1) / rate])
            values = np.concatenate([values, future_frames], axis=1)
            calls += 1
        if not calls:
            raise LabelError(f"timeline segment {i + 1} ({segment.action}, {segment.seconds:g} s) is shorter than one "
                             f"generator call ({future / rate:.2f} s at {rate:.4g} fps) and would never be generated")  # fmt: skip
    frames = int(round(ends[-1] * out_fps))
    take = at_times(times, values, np.arange(frames) / out_fps)
    bounds = [int(round(t * out_fps)) for t in starts] + [frames]
    records = [{**asdict(segment), "fps": float(rate), "start_frame": bounds[i], "end_frame": bounds[i + 1],
                "start_s": bounds[i] / out_fps, "end_s": bounds[i + 1] / out_fps}
               for i, (segment, rate) in enumerate(zip(segments, rates, strict=True))]  # fmt: skip
    return take.astype(np.float32), records
