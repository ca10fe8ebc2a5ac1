"""Synthetic subjects and their forward kinematics on the bml15 layout.

A pose is a dict of joint angles in radians, each (T,). Positions are built segment by segment
as parent + length * unit direction, so every bone keeps its length exactly. Body frame: X
forward, Y left, Z up (docs/conventions.md); the root's path and heading are applied last.
"""

from __future__ import annotations

from dataclasses import dataclass, field, replace

import numpy as np

from motionsynth.core.skeleton import BML15

# Bone lengths of the real library file ale_walk_nu_1 (shared/data/README.md), the template
# every synthetic body is scaled from; TEMPLATE_STATURE is the stature we assign to it.
TEMPLATE_BONES = {
    "neck_head": 0.171, "neck_shoulder": 0.157, "upper_arm": 0.297, "forearm": 0.281,
    "neck_pelvis": 0.516, "pelvis_hip": 0.120, "thigh": 0.454, "shank": 0.391,
}  # fmt: skip
TEMPLATE_STATURE = 1.74
STATURE_MEAN, STATURE_SD, STATURE_RANGE = 1.71, 0.085, (1.52, 1.92)  # adult, both sexes
SIDES = ("l", "r")
ROCKER_M_PER_RAD2 = 0.14

# Ids that read like the library's three-letter ids but are none of the real subjects' ids.
_REAL_IDS = set(
    "ale ali alx amc bar boo chr dav din dun ele emm gra ian jan jen jua kat lin mac mar mil ndy pet rac ros she shi ste vas".split()
)


@dataclass(frozen=True)
class Subject:
    """Anthropometrics and a personal style that persists across all of a subject's actions."""

    id: str
    stature: float
    bones: dict[str, float]
    ankle_height: float
    tempo: float  # walking cadence multiplier
    stride: float  # leg swing amplitude multiplier
    arm_swing: float
    arm_lag: float  # radians the arm swing lags anti-phase
    elbow: float  # resting elbow flexion, radians
    abduction: float  # resting arm abduction, radians
    lean: float  # trunk pitch, radians (forward positive)
    head: float  # head pitch, radians (down positive)
    shoulder_drop: float
    knee_bend: float  # extra stance knee flexion, radians
    speed_style: float  # arm-action tempo multiplier
    handedness: str  # "r" or "l": the arm that knocks and throws
    # the default ("hard") library's extra style (docs/synthetic.md); these defaults are the easy library's
    expressiveness: float = 1.0  # how strongly affect shows (per-recording intensity is drawn around it)
    amplitude_style: float = 1.0  # size of arm-action movements
    sway: float = 0.6  # postural sway while standing, degrees
    fidget: float = 0.0  # chance that a stretch of standing holds a fidget
    habits: dict = field(default_factory=dict)  # preferred variants and arm offsets (see habits())


def subject_ids(count: int, rng: np.random.Generator) -> list[str]:
    consonants, vowels = "bcdfghjklmnprstvwz", "aeiou"
    ids: list[str] = []
    while len(ids) < count:
        name = rng.choice(list(consonants)) + rng.choice(list(vowels)) + rng.choice(list(consonants))
        if name not in ids and name not in _REAL_IDS:
            ids.append(str(name))
    return ids


# the default library's ways of knocking, lifting and throwing, with their overall frequencies:
# a common way and a long tail of others, several of them close to another action's ways
KNOCK_WAYS = {"knuckles": 0.45, "fist": 0.15, "palm": 0.15, "low": 0.15, "frame": 0.1}
LIFT_FROM = {"floor": 0.4, "chair": 0.3, "table": 0.3}
LIFTS = {"squat": 0.45, "stoop": 0.3, "side": 0.25}
THROWS = {"overarm": 0.39, "sidearm": 0.12, "underarm": 0.12, "dart": 0.07, "chest": 0.1, "throw-in": 0.08,
          "toss": 0.04, "backhand": 0.08}  # fmt: skip


def habits(rng: np.random.Generator) -> dict:
    """A subject's habitual ways: preferred ways of knocking, lifting and throwing, how often both
    hands lift and the load goes overhead, the door height they knock at, and personal offsets of
    the arm's angles (radians)."""
    concentration = 0.3

    def preferred(ways: dict) -> tuple:
        return tuple(rng.dirichlet(concentration * len(ways) * np.array(list(ways.values()))))

    return {
        "throw": preferred(THROWS),
        "lift": preferred(LIFT_FROM),
        "lift_way": preferred(LIFTS),
        "knock": preferred(KNOCK_WAYS),
        "overhead": float(rng.uniform(0.0, 0.6)),
        "two_hands": float(rng.uniform(0.2, 1.0)),
        "knock_height": float(rng.uniform(70, 110)),
        "shoulder": float(np.radians(rng.normal(0.0, 15.0))),
        "elbow": float(np.radians(rng.normal(0.0, 18.0))),
        "pickup": float(rng.uniform(0.0, 0.6)),  # how often a throw starts by picking the ball up
    }


def _hard_style(subject: Subject, rng: np.random.Generator) -> Subject:
    """The default library's extra personal style on top of ``subject``."""
    return replace(
        subject,
        lean=subject.lean + float(np.radians(abs(rng.normal(0.0, 4.0)))),  # stoop
        speed_style=float(np.clip(rng.normal(1.0, 0.15), 0.7, 1.4)),
        expressiveness=float(np.clip(rng.normal(1.0, 0.35), 0.25, 1.8)),
        amplitude_style=float(np.clip(rng.normal(1.0, 0.12), 0.75, 1.3)),
        sway=float(rng.uniform(0.4, 1.4)),
        fidget=float(rng.uniform(0.15, 0.6)),
        habits=habits(rng),
    )


def make_subjects(count: int = 30, seed: int = 0, difficulty: str = "hard") -> list[Subject]:
    """``count`` subjects drawn from adult ranges; deterministic for a seed. The hard library's
    subjects are the easy library's with more personal style (stoop, expressiveness, movement
    size, sway, fidgeting), drawn from a stream of their own."""
    rng = np.random.default_rng([seed, 1])
    extra = np.random.default_rng([seed, 2])
    subjects = []
    for sid in subject_ids(count, rng):
        stature = float(np.clip(rng.normal(STATURE_MEAN, STATURE_SD), *STATURE_RANGE))
        scale = stature / TEMPLATE_STATURE
        bones = {k: float(v * scale * rng.normal(1.0, 0.03)) for k, v in TEMPLATE_BONES.items()}
        subjects.append(
            Subject(
                id=sid,
                stature=stature,
                bones=bones,
                ankle_height=float(0.105 * scale * rng.normal(1.0, 0.05)),
                tempo=float(rng.normal(1.0, 0.06)),
                stride=float(rng.normal(1.0, 0.08)),
                arm_swing=float(np.clip(rng.normal(1.0, 0.22), 0.45, 1.6)),
                arm_lag=float(np.radians(rng.normal(38.0, 10.0))),
                elbow=float(np.radians(rng.normal(14.0, 5.0))),
                abduction=float(np.radians(rng.normal(9.0, 2.5))),
                lean=float(np.radians(rng.normal(-2.0, 2.5))),
                head=float(np.radians(rng.normal(0.0, 4.0))),
                shoulder_drop=float(np.radians(rng.normal(2.0, 3.0))),
                knee_bend=float(np.radians(abs(rng.normal(0.0, 3.0)))),
                speed_style=float(rng.normal(1.0, 0.08)),
                handedness="l" if rng.random() < 0.1 else "r",
            )
        )
        if difficulty == "hard":
            subjects[-1] = _hard_style(subjects[-1], extra)
    return subjects


def standing_pose(subject: Subject, frames: int) -> dict[str, np.ndarray]:
    """The subject's relaxed standing posture, every angle (T,) radians."""
    ones = np.ones(frames)
    pose = {name: 0.0 * ones for name in ("pelvis_rot", "pelvis_obl", "side", "twist")}
    pose["lean"] = subject.lean * ones
    pose["head"] = subject.head * ones
    for s in SIDES:
        pose[f"hip_flex_{s}"] = 0.0 * ones
        pose[f"hip_abd_{s}"] = np.radians(2.0) * ones
        pose[f"knee_{s}"] = (np.radians(3.0) + subject.knee_bend) * ones
        pose[f"sh_flex_{s}"] = np.radians(3.0) * ones
        pose[f"sh_abd_{s}"] = subject.abduction * ones
        pose[f"elbow_{s}"] = subject.elbow * ones
    return pose


def _unit(v: np.ndarray) -> np.ndarray:
    return v / np.linalg.norm(v, axis=-1, keepdims=True)


def _turn(v: np.ndarray, angle: np.ndarray) -> np.ndarray:
    """Rotate (T, 3) vectors about Z by (T,) radians."""
    c, s = np.cos(angle), np.sin(angle)
    return np.stack([c * v[:, 0] - s * v[:, 1], s * v[:, 0] + c * v[:, 1], v[:, 2]], axis=-1)


def limb_direction(flexion: np.ndarray, abduction: np.ndarray, side: str) -> np.ndarray:
    """(T, 3) unit direction of a limb hanging from its joint: flexion swings it forward in the
    sagittal plane (0 = down, pi/2 = forward, pi = up), abduction swings it outward."""
    outward = 1.0 if side == "l" else -1.0
    ca = np.cos(abduction)
    return np.stack([ca * np.sin(flexion), outward * np.sin(abduction), -ca * np.cos(flexion)], axis=-1)


def _bend(parent: np.ndarray, hint: np.ndarray, angle: np.ndarray) -> np.ndarray:
    """Direction ``angle`` radians away from ``parent`` towards ``hint`` (made orthogonal)."""
    across = _unit(hint - np.sum(hint * parent, -1, keepdims=True) * parent)
    return np.cos(angle)[:, None] * parent + np.sin(angle)[:, None] * across


def body_positions(subject: Subject, pose: dict[str, np.ndarray]) -> np.ndarray:
    """(T, 15, 3) joint positions in the body frame, pelvis over the origin at height 0."""
    b = subject.bones
    frames = len(pose["lean"])
    out = np.zeros((frames, BML15.num_joints, 3))
    j = BML15.index
    zero = np.zeros(frames)
    left_pelvis = _turn(
        np.stack([zero, np.cos(pose["pelvis_obl"]), np.sin(pose["pelvis_obl"])], -1), -pose["pelvis_rot"]
    )
    trunk = np.stack(
        [
            np.sin(pose["lean"]) * np.cos(pose["side"]),
            np.sin(pose["side"]),
            np.cos(pose["lean"]) * np.cos(pose["side"]),
        ],
        -1,
    )
    out[:, j("neck")] = b["neck_pelvis"] * trunk
    head = np.stack([np.sin(pose["lean"] + pose["head"]), zero, np.cos(pose["lean"] + pose["head"])], -1)
    out[:, j("head")] = out[:, j("neck")] + b["neck_head"] * head
    trunk_left = _turn(np.stack([zero, np.ones(frames), zero], -1), pose["twist"])
    trunk_left = _unit(trunk_left - np.sum(trunk_left * trunk, -1, keepdims=True) * trunk)
    for side, name, sign in (("l", "left", 1.0), ("r", "right", -1.0)):
        out[:, j(f"{name}_hip")] = sign * b["pelvis_hip"] * left_pelvis
        thigh = limb_direction(pose[f"hip_flex_{side}"], pose[f"hip_abd_{side}"], side)
        out[:, j(f"{name}_knee")] = out[:, j(f"{name}_hip")] + b["thigh"] * thigh
        backward = np.broadcast_to([-1.0, 0.0, 0.0], thigh.shape)
        out[:, j(f"{name}_ankle")] = out[:, j(f"{name}_knee")] + b["shank"] * _bend(
            thigh, backward, pose[f"knee_{side}"]
        )
        drop = subject.shoulder_drop
        shoulder = _unit(sign * trunk_left * np.cos(drop) - trunk * np.sin(drop))
        out[:, j(f"{name}_shoulder")] = out[:, j("neck")] + b["neck_shoulder"] * shoulder
        flexion = pose[f"sh_flex_{side}"]
        upper = _turn(limb_direction(flexion, pose[f"sh_abd_{side}"], side), pose["twist"])
        out[:, j(f"{name}_elbow")] = out[:, j(f"{name}_shoulder")] + b["upper_arm"] * upper
        hint = _turn(np.stack([np.cos(flexion), zero, np.sin(flexion)], -1), pose["twist"])
        out[:, j(f"{name}_wrist")] = out[:, j(f"{name}_elbow")] + b["forearm"] * _bend(
            upper, hint, pose[f"elbow_{side}"]
        )
    return out


def place_in_world(subject: Subject, body: np.ndarray, heading: np.ndarray, start: np.ndarray) -> np.ndarray:
    """(T, 15, 3) world positions: the supporting (lower) foot stays put on the floor.

    Pelvis height puts the supporting ankle at the subject's ankle height (plus the foot
    rocker). The pelvis moves
    horizontally by minus the supporting ankle's displacement (each ankle's displacement
    weighted by how much lower it is than the other), so gait speed follows from the leg motion
    and the feet do not skate.
    """
    j = BML15.index
    ankles = body[:, [j("left_ankle"), j("right_ankle")]]  # (T, 2, 3)
    shanks = ankles - body[:, [j("left_knee"), j("right_knee")]]
    pitch = np.arctan2(shanks[..., 0], -shanks[..., 2])
    # Foot rocker: with the shank inclined (heel strike, push-off) the ankle rides higher above
    # the floor than over a flat foot, which flattens the pelvis's vertical path.
    clearance = subject.ankle_height + ROCKER_M_PER_RAD2 * pitch**2 - ankles[..., 2]  # (T, 2)
    height = clearance.max(axis=1)
    left_lower = 1.0 / (1.0 + np.exp(np.clip((clearance[:, 1] - clearance[:, 0]) / 0.008, -50, 50)))
    moves = [np.diff(_turn(ankles[:, k], heading)[:, :2], axis=0) for k in range(2)]
    weight = 0.5 * (left_lower[1:] + left_lower[:-1])[:, None]
    step = -(weight * moves[0] + (1.0 - weight) * moves[1])
    path = np.concatenate([start[None, :2], start[None, :2] + np.cumsum(step, axis=0)])
    world = np.stack([_turn(body[:, k], heading) for k in range(body.shape[1])], axis=1)
    world[..., :2] += path[:, None, :]
    world[..., 2] += height[:, None]
    return world
