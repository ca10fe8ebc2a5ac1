"""Joint-angle trajectories of the library's four actions, shaped by affect and subject style.

Affect directions follow the biological-motion literature (Roether et al. 2009, J. Vision;
Gross, Crane & Fredrickson 2012, Cognition & Emotion; Pollick et al. 2001, Cognition): sad is
slower and smaller with the head and trunk lowered; angry is faster, larger and more abrupt;
happy is faster and bouncier. The sizes are kept comparable to differences between people so
that affect is learnable but subtle (docs/synthetic.md gives the measured accuracies).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from motionsynth.data.synthetic.body import SIDES, Subject, standing_pose

RAD = np.pi / 180.0


@dataclass(frozen=True)
class Affect:
    tempo: float  # speed of movement
    amplitude: float  # size of movement
    arm: float  # arm swing in walking
    head: float  # head pitch offset, radians (down positive)
    lean: float  # trunk pitch offset, radians
    bounce: float  # extra knee flexion in stance, radians
    abrupt: float  # 0 smooth .. 1 abrupt transitions


AFFECTS = {
    "neutral": Affect(1.00, 1.00, 1.00, 0.0, 0.0, 0.0, 0.0),
    "happy": Affect(1.05, 1.04, 1.12, -3 * RAD, -1 * RAD, 4 * RAD, 0.2),
    "angry": Affect(1.08, 1.07, 1.2, 2 * RAD, 2 * RAD, 0.0, 0.5),
    "sad": Affect(0.9, 0.9, 0.72, 9 * RAD, 3 * RAD, -1 * RAD, 0.0),
}
WALK_HZ = 0.82  # neutral stride frequency of the template walker (real file: 0.82 Hz)


def _smoothstep(x: np.ndarray) -> np.ndarray:
    x = np.clip(x, 0.0, 1.0)
    return x * x * x * (10 - 15 * x + 6 * x * x)  # minimum-jerk profile


def _bump(cycle: np.ndarray, centre: float, width: float) -> np.ndarray:
    d = (cycle - centre + 0.5) % 1.0 - 0.5
    return np.exp(-0.5 * (d / width) ** 2)


def _smooth_noise(rng: np.random.Generator, frames: int, fps: float, seconds: float) -> np.ndarray:
    """Zero-mean unit-ish noise varying on a time scale of ``seconds``."""
    knots = max(2, int(frames / (seconds * fps)) + 2)
    return np.interp(np.arange(frames), np.linspace(0, frames - 1, knots), rng.normal(size=knots))


def walk(
    subject: Subject, affect: Affect, rng: np.random.Generator, seconds: float, fps: float
) -> tuple[dict, np.ndarray]:
    """A walk along a path with turns, starting and ending at rest. Returns (pose, heading)."""
    frames = int(seconds * fps)
    t = np.arange(frames) / fps
    rest_in, rest_out = rng.uniform(0.8, 1.4), rng.uniform(0.8, 1.4)
    envelope = _smoothstep((t - rest_in) / 1.2) * _smoothstep((seconds - rest_out - t) / 1.2)
    frequency = (
        WALK_HZ
        * subject.tempo
        * affect.tempo
        * rng.normal(1.0, 0.02)
        * (1 + 0.015 * _smooth_noise(rng, frames, fps, 3.0))
    )
    phase = 2 * np.pi * np.cumsum(frequency) / fps
    amp = subject.stride * affect.amplitude * rng.normal(1.0, 0.03)
    arm = subject.arm_swing * affect.arm * rng.normal(1.0, 0.05)
    pose = standing_pose(subject, frames)
    for side, shift in zip(SIDES, (0.0, np.pi)):
        phi = phase + shift
        cycle = (phi / (2 * np.pi)) % 1.0
        pose[f"hip_flex_{side}"] += envelope * (6 * RAD + amp * (22 * RAD * np.cos(phi) + 2 * RAD * np.cos(2 * phi)))
        knee = (
            2 * RAD
            + affect.bounce
            + amp * (14 * RAD * _bump(cycle, 0.12, 0.06))
            + np.sqrt(amp) * 63 * RAD * _bump(cycle, 0.71, 0.095)
        )
        pose[f"knee_{side}"] += envelope * knee
        swing = phi + np.pi - subject.arm_lag
        sharp = affect.abrupt * 3 * RAD * np.cos(3 * swing)
        pose[f"sh_flex_{side}"] += envelope * arm * (17 * RAD * np.cos(swing) + sharp)
        pose[f"elbow_{side}"] += envelope * arm * 10 * RAD * (1 + np.cos(swing)) / 2
    pose["pelvis_rot"] += envelope * amp * 4 * RAD * np.cos(phase)
    pose["twist"] += 0.6 * pose["pelvis_rot"]
    pose["pelvis_obl"] += envelope * 3 * RAD * np.sin(phase)
    pose["side"] += envelope * 1.2 * RAD * np.sin(phase)
    pose["lean"] += envelope * (affect.lean + 1 * RAD * np.cos(2 * phase))
    pose["head"] += envelope * affect.head
    heading = _path_heading(rng, t, envelope, fps)
    return pose, heading


def _path_heading(rng: np.random.Generator, t: np.ndarray, envelope: np.ndarray, fps: float) -> np.ndarray:
    """Heading (radians) of a closed path: straight stretches and turns of one direction."""
    rate = np.zeros_like(t)
    direction = rng.choice([-1.0, 1.0])
    clock = rng.uniform(2.5, 4.0)
    while clock < t[-1]:
        turn = rng.uniform(100, 140) * RAD
        length = rng.uniform(1.6, 2.4)
        rate += direction * turn / length * ((t >= clock) & (t < clock + length))
        clock += length + rng.uniform(3.0, 4.5)
    rate = np.convolve(rate, np.ones(int(0.4 * fps)) / int(0.4 * fps), mode="same") * envelope
    return rng.uniform(0, 2 * np.pi) + np.cumsum(rate) / fps


@dataclass(frozen=True)
class Key:
    """Move to ``targets`` (angle name -> radians) over ``move`` s, then hold ``hold`` s."""

    move: float
    hold: float
    targets: dict


def key_frames(key: Key, fps: float) -> tuple[int, int]:
    """(moving, holding) frames that :func:`animate` gives ``key``."""
    return max(1, int(key.move * fps)), int(key.hold * fps)


def animate(keys: list[Key], rest: dict, fps: float, abrupt: float) -> dict:
    """Angles (T,) through keyframes with minimum-jerk moves; abrupt moves arrive early."""
    names = list(rest)
    current = {n: float(rest[n][0]) for n in names}
    pieces = {n: [] for n in names}
    for key in keys:
        frames_move, frames_hold = key_frames(key, fps)
        s = _smoothstep(np.arange(1, frames_move + 1) / frames_move * (1 + abrupt))
        for n in names:
            target = float(key.targets.get(n, current[n]))
            pieces[n].append(current[n] + (target - current[n]) * s)
            pieces[n].append(np.full(frames_hold, target))
            current[n] = target
    return {n: np.concatenate(p) for n, p in pieces.items()}


def _rest_values(subject: Subject) -> dict:
    return {n: float(v[0]) for n, v in standing_pose(subject, 1).items()}


def _scaled(rest: dict, targets: dict, amplitude: float) -> dict:
    """Targets pulled towards (amplitude < 1) or pushed beyond (> 1) the rest pose."""
    return {n: rest[n] + amplitude * (v - rest[n]) for n, v in targets.items()}


def jittered(keys: list, rest: dict, rng, tempo: float, amplitude: float, move_sd: float, hold_sd: float) -> list:
    """Keys with each move and hold time drawn around its own over ``tempo`` (relative spreads
    ``move_sd``, ``hold_sd``) and targets scaled by ``amplitude`` about the rest pose."""
    return [
        Key(k.move * rng.normal(1.0, move_sd) / tempo, k.hold * rng.normal(1.0, hold_sd) / tempo,
            _scaled(rest, k.targets, amplitude))
        for k in keys
    ]  # fmt: skip


def arm_action(
    action: str, subject: Subject, affect: Affect, rng: np.random.Generator, fps: float
) -> tuple[dict, np.ndarray]:
    """Knock, lift or throw from rest to rest. Returns (pose, heading)."""
    rest = _rest_values(subject)
    tempo = affect.tempo * subject.speed_style * rng.normal(1.0, 0.05)
    amplitude = affect.amplitude * rng.normal(1.0, 0.05)
    d = subject.handedness
    o = "l" if d == "r" else "r"
    sign = 1.0 if d == "r" else -1.0
    builders = {"knock": _knock_keys, "lift": _lift_keys, "throw": _throw_keys}
    try:
        build = builders[action]
    except KeyError:
        raise ValueError(f"unknown synthetic action {action!r}") from None
    keys = build(rest, d, o, sign, affect, rng)
    jitter = jittered(keys, rest, rng, tempo, amplitude, 0.08, 0.1)
    head_rest = [Key(0.0, rng.uniform(1.2, 1.6), {})]
    tail_rest = [Key(0.9 / tempo, rng.uniform(1.2, 1.6), dict(rest))]
    frames_rest = {n: np.array([v]) for n, v in rest.items()}
    pose = animate(head_rest + jitter + tail_rest, frames_rest, fps, affect.abrupt)
    pose = _time_warp(pose, rng)
    frames = len(pose["lean"])
    pose["head"] = pose["head"] + affect.head
    pose["lean"] = pose["lean"] + affect.lean
    pose["side"] = pose["side"] + 0.6 * RAD * _smooth_noise(rng, frames, fps, 1.5)  # postural sway
    heading = np.full(frames, rng.uniform(0, 2 * np.pi))
    return pose, heading


def _time_warp(pose: dict, rng: np.random.Generator) -> dict:
    """A smooth monotonic warp of time, so no two repetitions share one timing."""
    return warp_with_times(pose, rng)[0]


def warp_with_times(pose: dict, rng: np.random.Generator) -> tuple[dict, np.ndarray]:
    """:func:`_time_warp`, and for each output frame the input frame it shows."""
    frames = len(next(iter(pose.values())))
    u = np.arange(frames) / max(frames - 1, 1)
    warped = (u + rng.uniform(-0.12, 0.12) * np.sin(np.pi * u) * np.sin(np.pi * u * rng.uniform(1, 2))) * (frames - 1)
    warped = np.maximum.accumulate(np.clip(warped, 0, frames - 1))
    return {n: np.interp(warped, np.arange(frames), v) for n, v in pose.items()}, warped


def _knock_keys(rest, d, o, sign, affect, rng) -> list[Key]:
    counts = {"angry": (4, 7), "sad": (2, 4), "happy": (3, 6)}.get(_name(affect), (3, 5))
    strength = {"angry": 1.35, "sad": 0.7, "happy": 1.1}.get(_name(affect), 1.0)
    raised = {f"sh_flex_{d}": 95 * RAD, f"sh_abd_{d}": 12 * RAD, f"elbow_{d}": 95 * RAD, "lean": rest["lean"] + 3 * RAD}
    hit = dict(raised, **{f"elbow_{d}": (95 - 16 * strength) * RAD, f"sh_flex_{d}": (95 + 5 * strength) * RAD})
    keys = [Key(0.7, 0.15, raised)]
    for _ in range(int(rng.integers(*counts))):
        keys += [Key(0.09, 0.02, hit), Key(0.11, 0.05, raised)]
    return keys + [Key(0.0, 0.3, {})]


def _lift_keys(rest, d, o, sign, affect, rng) -> list[Key]:
    both = lambda name, value: {f"{name}_l": value, f"{name}_r": value}  # noqa: E731
    down = {
        "lean": 60 * RAD,
        "head": -10 * RAD,
        **both("hip_flex", 35 * RAD),
        **both("knee", 60 * RAD),
        **both("sh_flex", 10 * RAD),
        **both("elbow", 8 * RAD),
    }
    up = {
        "lean": rest["lean"] + 3 * RAD,
        "head": rest["head"],
        **both("hip_flex", 2 * RAD),
        **both("knee", 5 * RAD),
        **both("sh_flex", 40 * RAD),
        **both("elbow", 95 * RAD),
    }
    place = {**both("sh_flex", 55 * RAD), **both("elbow", 60 * RAD)}
    return [Key(1.1, 0.4, down), Key(1.2, 0.8, up), Key(0.6, 0.4, place)]


def _throw_keys(rest, d, o, sign, affect, rng) -> list[Key]:
    wind = {
        f"sh_flex_{d}": 150 * RAD,
        f"sh_abd_{d}": 35 * RAD,
        f"elbow_{d}": 100 * RAD,
        "twist": -25 * RAD * sign,
        f"sh_flex_{o}": 55 * RAD,
        f"elbow_{o}": 40 * RAD,
        "lean": -6 * RAD,
    }
    release = {
        f"sh_flex_{d}": 35 * RAD,
        f"sh_abd_{d}": 15 * RAD,
        f"elbow_{d}": 12 * RAD,
        "twist": 25 * RAD * sign,
        "lean": 18 * RAD,
        f"sh_flex_{o}": -5 * RAD,
        f"elbow_{o}": 30 * RAD,
    }
    follow = {f"sh_flex_{d}": 10 * RAD, "lean": 22 * RAD}
    return [Key(0.9, 0.2, wind), Key(0.22, 0.05, release), Key(0.3, 0.5, follow)]


def _name(affect: Affect) -> str:
    return next(name for name, a in AFFECTS.items() if a == affect)
