"""Small motions for tests, made with the synthetic generator (fast, deterministic)."""

from __future__ import annotations

from functools import cache

from motionsynth import Motion
from motionsynth.data.synthetic.library import SyntheticSpec, make_recording, recordings

SMALL = SyntheticSpec(subjects=4, repetitions=2, walks=1, walk_seconds=12.0)


@cache
def recording(
    action: str = "walk", affect: str = "neutral", subject: int = 0, repetition: int = 1, spec: SyntheticSpec = SMALL
) -> Motion:
    for item in recordings(spec, subject):
        if item[2:] == (action, affect, repetition):
            return make_recording(spec, *item)
    raise KeyError((action, affect, subject, repetition))


def free_port() -> int:
    """A TCP port on this machine that nothing listens on now (for torchrun's rendezvous)."""
    import socket

    with socket.socket() as probe:
        probe.bind(("127.0.0.1", 0))
        return probe.getsockname()[1]
