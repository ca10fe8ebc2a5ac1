"""Small motions for tests, made with the synthetic generator (fast, deterministic)."""

from __future__ import annotations

import contextlib
import io
import subprocess
from functools import cache

import numpy as np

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


def short_clips(actions, subjects: int, repetitions: int, seconds=(1, 3), seed: int = 0) -> list:
    """Clips as a user's data set has them: ``subjects`` with ids of their own (p01, ...),
    ``actions`` of their own names and no affect, ``repetitions`` clips of each lasting
    ``seconds`` (uniform) at 30 fps, each with three dropped frames filled as gaps."""
    from motionsynth.data.preprocess import resample

    rng = np.random.default_rng(seed)
    clips = []
    for s in range(subjects):
        for i, action in enumerate(actions):
            source = resample(recording(("knock", "lift", "throw", "walk")[i % 4], "neutral", s % 4), 30.0)
            for rep in range(repetitions):
                frames = int(rng.integers(round(seconds[0] * 30), round(seconds[1] * 30) + 1))
                start = (i // 4) * 40 + rep * 10
                positions = source.positions[start : start + frames].copy()
                gaps = np.zeros(positions.shape[:2], bool)
                gaps[frames // 2 : frames // 2 + 3, :] = True  # three dropped frames, filled
                clips.append(source.with_positions(positions, gaps=gaps, labels={"action": action},
                                                   subject=f"p{s + 1:02d}", metadata={"rep": rep}))  # fmt: skip
    return clips


def in_process(*args: str) -> subprocess.CompletedProcess:
    """``motionsynth ARGS`` through ``motionsynth.cli.main.main`` in this process: the exit
    status and what it printed, as a subprocess would give them, without the seconds of a fresh
    interpreter importing torch (tests that need the real entry point start one)."""
    from motionsynth.cli.main import main

    out, err = io.StringIO(), io.StringIO()
    with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
        try:
            code = main(list(args))
        except SystemExit as exit:  # argparse's usage errors
            code = exit.code if isinstance(exit.code, int) else 2
    return subprocess.CompletedProcess(["motionsynth", *args], code, out.getvalue(), err.getvalue())
