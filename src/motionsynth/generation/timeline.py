"""Timelines: one continuous motion through several actions and affects.

The generator is autoregressive and conditioned chunk by chunk, so a timeline is a control
vector per generator call: each segment's control from the first chunk that starts inside it
(boundaries fall on chunk starts), optionally blended linearly over ``blend_chunks`` chunks.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass

import numpy as np

from motionsynth.core.errors import LabelError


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


def plan(segments: list[Segment], controls: np.ndarray, fps: float, prior: int, future: int,
         blend_chunks: int = 0) -> tuple[int, int, np.ndarray, list[dict]]:  # fmt: skip
    """(frames, generator calls, (calls, Y) control per call, segment records) for segments
    with one-hot ``controls`` (S, Y) at ``fps``: segment i's control from the first chunk
    starting at or after its start; records give each segment's frames and seconds."""
    if blend_chunks < 0:
        raise LabelError(f"blend_chunks must be 0 or more, got {blend_chunks}")
    ends = np.cumsum([s.seconds for s in segments])
    frames = int(round(ends[-1] * fps))
    if frames <= prior:
        raise LabelError(
            f"a timeline must last more than its {prior} seed frames ({prior / fps:.2f} s); got {ends[-1]:g} s"
        )
    calls = -(-(frames - prior) // future)
    starts = prior + future * np.arange(calls)  # the frame each call begins
    owner = np.minimum(np.searchsorted(ends, starts / fps, side="right"), len(segments) - 1)
    per_call = controls[owner].astype(np.float32)
    for call in np.flatnonzero(np.diff(owner)) + 1:  # the first call of a new segment
        for j in range(min(blend_chunks, calls - call)):
            w = (j + 1) / (blend_chunks + 1)
            per_call[call + j] = (1 - w) * controls[owner[call - 1]] + w * controls[owner[call]]
    first_call = [int(np.argmax(owner == i)) if (owner == i).any() else None for i in range(len(segments))]
    records, start = [], 0
    for i, segment in enumerate(segments):
        later = [int(starts[c]) for c in first_call[i + 1 :] if c is not None]
        end = min(later[0], frames) if later else frames
        if first_call[i] is None:
            raise LabelError(f"timeline segment {i + 1} ({segment.action}, {segment.seconds:g} s) is shorter than one "
                             f"generator call ({future / fps:.2f} s) and would never be generated")  # fmt: skip
        records.append({**asdict(segment), "start_frame": start, "end_frame": end,
                        "start_s": start / fps, "end_s": end / fps})  # fmt: skip
        start = end
    return frames, calls, per_call, records
