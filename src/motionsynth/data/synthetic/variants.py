"""The default ("hard") library's arm actions: several ways of doing each, idling in between.

Real people knock, lift and throw in many ways, and the ways overlap across actions: a parcel
placed on a shelf raises the arm as high as a knock; an underarm throw starts with the bend of
a lift; between repetitions people sway, shift their weight and touch their face. This module
draws, per recording:

- **knock**: either hand (the dominant one 65 %), a door at chest to head height, two to seven
  knocks in each of one to three bursts, a per-knock tempo; with the knuckles, the side of the
  fist, a flat hand, at a low hatch or with the other hand on the door frame;
- **lift**: from the floor, a chair or a table, with one hand or both, squatting, stooping or
  from the side, carried to the chest and placed anywhere from table to shelf height or
  overhead;
- **throw**: overarm, sidearm, underarm, a dart, a two-handed chest pass or overhead throw-in,
  a gentle toss or a backhand, with a varied wind-up and follow-through;
- each subject's habitual ways (``body.habits``): a long tail of rarer ways, several close to
  another action's, each done mostly by the few subjects who prefer it;
- **idle** before, between and after: postural sway, weight shifts and, at the subject's own
  rate, fidgets (touching the face, adjusting clothes, clasped or folded arms, waving,
  reaching, stretching, pointing);
- **affect** at a per-recording intensity (the subject's expressiveness times a random factor),
  so affects overlap as they do between people.

Every variant is a real way of performing the labelled action; labels are never wrong and the
markers carry only the library's 2 mm noise (docs/synthetic.md measures what this does).
"""

from __future__ import annotations

from dataclasses import fields

import numpy as np

from motionsynth.data.synthetic.actions import (
    AFFECTS,
    RAD,
    Affect,
    Key,
    _name,
    _rest_values,
    _smooth_noise,
    animate,
    jittered,
    key_frames,
    warp_with_times,
)
from motionsynth.data.synthetic.body import KNOCK_WAYS, LIFT_FROM, LIFTS, THROWS, Subject

KNOCKS = {"angry": (3, 8), "sad": (2, 5), "happy": (3, 7), "neutral": (2, 6)}  # [low, high) per burst
STRENGTH = {"angry": 1.35, "sad": 0.7, "happy": 1.1, "neutral": 1.0}


def intensity(affect: Affect, k: float) -> Affect:
    """``affect`` expressed at intensity ``k`` (0 neutral, 1 as defined, above 1 stronger)."""
    neutral = AFFECTS["neutral"]
    return Affect(
        *(getattr(neutral, f.name) + k * (getattr(affect, f.name) - getattr(neutral, f.name)) for f in fields(Affect))
    )


def affect_intensity(subject: Subject, rng: np.random.Generator) -> float:
    """How strongly one recording shows its affect: the subject's expressiveness, varied."""
    return float(subject.expressiveness * rng.uniform(0.35, 1.25))


def arm_action(
    action: str, subject: Subject, affect: Affect, rng: np.random.Generator, fps: float
) -> tuple[dict, np.ndarray, dict]:
    """Knock, lift or throw with idle time around it, starting and ending at rest.
    Returns (pose, heading, variant): ``variant`` says how it was done (hand, kind, intensity)."""
    builders = {"knock": _knock, "lift": _lift, "throw": _throw}
    if action not in builders:
        raise ValueError(f"unknown synthetic action {action!r}")
    name = _name(affect)
    k = affect_intensity(subject, rng)
    style = intensity(affect, k)
    rest = _rest_values(subject)
    tempo = style.tempo * subject.speed_style * rng.lognormal(0.0, 0.35)
    amplitude = style.amplitude * subject.amplitude_style * rng.lognormal(0.0, 0.2)
    dominant = subject.handedness
    hand = dominant if rng.random() < (0.9 if action == "throw" else 0.65) else _other(dominant)
    variant: dict = {"hand": hand, "affect_intensity": round(k, 3)}
    moves = builders[action](rest, hand, name, k, rng, subject.habits, variant)
    timed = jittered(moves, rest, rng, tempo, amplitude, 0.1, 0.15)
    timed = _via_points(timed, rest, rng)
    keys = [Key(0.0, rng.uniform(0.3, 0.6), {})]
    still = _frames(keys, fps)  # the recording starts (and ends) with this long a still rest
    idle = {"knock": 2.5, "lift": 3.2, "throw": 1.8}[action]
    keys += _idle(rest, subject, rng, rng.uniform(0.3, idle))
    start = _frames(keys, fps)
    keys += timed
    end = _frames(keys, fps)
    keys += [Key(0.8 / tempo, 0.0, dict(rest))]
    keys += _idle(rest, subject, rng, rng.uniform(0.3, idle))
    keys += [Key(0.0, rng.uniform(0.3, 0.6), {})]
    frames_rest = {n: np.array([v]) for n, v in rest.items()}
    pose, times = warp_with_times(animate(keys, frames_rest, fps, style.abrupt), rng)
    span = np.searchsorted(times, [start, end])
    variant["action_s"] = [round(float(span[0]) / fps, 2), round(float(span[1]) / fps, 2)]
    _free_arm(pose, moves, hand, rng, still)
    frames = len(pose["lean"])
    pose["head"] = pose["head"] + style.head
    pose["lean"] = pose["lean"] + style.lean
    pose["side"] = pose["side"] + subject.sway * RAD * _smooth_noise(rng, frames, fps, 1.5)
    pose["twist"] = pose["twist"] + 0.5 * subject.sway * RAD * _smooth_noise(rng, frames, fps, 2.0)
    return pose, np.full(frames, rng.uniform(0, 2 * np.pi)), variant


def _habitual(targets: dict, habit: dict) -> dict:
    """Arm targets moved by the subject's personal offsets (shoulder flexion, elbow)."""
    out = dict(targets)
    for name in targets:
        if name.startswith("sh_flex_"):
            out[name] = targets[name] + habit.get("shoulder", 0.0)
        elif name.startswith("elbow_"):
            out[name] = max(targets[name] + habit.get("elbow", 0.0), 0.0)
    return out


def _via_points(keys: list[Key], rest: dict, rng: np.random.Generator) -> list[Key]:
    """Each long move split at a random via-point off the straight path in joint space, so no two
    repetitions trace the same arm path."""
    out, current = [], dict(rest)
    for key in keys:
        if key.move > 0.3 and key.targets:
            via = {}
            for n, v in key.targets.items():
                start = current.get(n, rest[n])
                offset = rng.normal(0.0, 10.0) * RAD if n.startswith(("sh_", "elbow")) else rng.normal(0.0, 3.0) * RAD
                via[n] = start + rng.uniform(0.35, 0.65) * (v - start) + offset
            split = rng.uniform(0.4, 0.6)
            out += [Key(key.move * split, 0.0, via), Key(key.move * (1 - split), key.hold, key.targets)]
        else:
            out.append(key)
        current.update(key.targets)
    return out


FREE_ARM = {  # what the arm not used does during a recording: (shoulder flexion, abduction, elbow), degrees
    "hanging": (3, 8, 12),
    "pocket": (-8, 12, 35),
    "thigh": (12, 10, 25),
    "belly": (25, 5, 95),
    "bag": (0, 12, 5),
    "behind": (-25, 5, 60),
}


def _free_arm(pose: dict, moves: list[Key], hand: str, rng: np.random.Generator, still: int) -> None:
    """The arm that the action leaves free holds a posture of its own (pocket, thigh, bag...) all
    through the recording, or moves into it after the first ``still`` frames and out of it before
    the last; in place."""
    free = _other(hand)
    if any(n.endswith(f"_{free}") and n.startswith(("sh_", "elbow")) for m in moves for n in m.targets):
        return  # both arms take part
    kind = rng.choice(list(FREE_ARM))
    flex, abd, elbow = (v * RAD + rng.normal(0, 5) * RAD for v in FREE_ARM[kind])
    frames = len(pose["lean"])
    t = np.arange(frames)
    blend = np.clip(np.minimum(t - still, frames - 1 - still - t) / 30.0, 0, 1)  # after the still rest
    blend = blend if rng.random() < 0.5 else np.ones(frames)
    for name, value in ((f"sh_flex_{free}", flex), (f"sh_abd_{free}", abd), (f"elbow_{free}", elbow)):
        pose[name] = pose[name] + blend * (value - pose[name][0])


def _frames(keys: list[Key], fps: float) -> int:
    """Frames that :func:`animate` makes of ``keys``."""
    return sum(sum(key_frames(k, fps)) for k in keys)


def _other(side: str) -> str:
    return "l" if side == "r" else "r"


def _sign(side: str) -> float:
    return 1.0 if side == "r" else -1.0


def _idle(rest: dict, subject: Subject, rng: np.random.Generator, seconds: float) -> list[Key]:
    """Standing about for ``seconds``: holds, weight shifts and the subject's fidgets."""
    keys: list[Key] = []
    left = seconds
    while left > 0.25:
        if rng.random() < subject.fidget:
            gesture = _fidget(rest, rng)
            left -= sum(k.move + k.hold for k in gesture)
            keys += gesture
        elif rng.random() < 0.5:
            side = rng.choice(["l", "r"])
            shift = {
                "side": rest["side"] + rng.uniform(2.0, 4.0) * RAD * (1 if side == "l" else -1),
                "pelvis_obl": rest["pelvis_obl"] + rng.uniform(2.0, 4.0) * RAD * (1 if side == "l" else -1),
                f"knee_{_other(side)}": rest[f"knee_{_other(side)}"] + rng.uniform(5.0, 12.0) * RAD,
            }
            move, hold = rng.uniform(0.6, 1.0), rng.uniform(0.3, 1.2)
            keys += [Key(move, hold, shift), Key(move, 0.0, {n: rest[n] for n in shift})]
            left -= 2 * move + hold
        else:
            hold = min(left, rng.uniform(0.3, 1.0))
            keys.append(Key(0.0, hold, {}))
            left -= hold
    return keys


def _fidget(rest: dict, rng: np.random.Generator) -> list[Key]:
    """One gesture made while standing about, back to rest at the end: touching the face,
    adjusting clothes, hands clasped in front, folded arms, waving, reaching for something, stretching
    or pointing. Several resemble a part of a labelled action, as everyday gestures do."""
    s = rng.choice(["l", "r"])
    kind = rng.choice(["face", "adjust", "clasp", "fold", "wave", "reach", "stretch", "point"])
    move, hold = rng.uniform(0.4, 0.8), rng.uniform(0.2, 1.0)
    u = rng.uniform
    both = lambda name, low, high: {f"{name}_{t}": u(low, high) * RAD for t in "lr"}  # noqa: E731
    if kind == "face":
        target = {f"sh_flex_{s}": u(80, 115) * RAD, f"elbow_{s}": u(115, 135) * RAD, f"sh_abd_{s}": u(5, 20) * RAD,
                  "head": rest["head"] + u(0, 8) * RAD}  # fmt: skip
    elif kind == "adjust":
        target = {f"sh_flex_{s}": u(15, 45) * RAD, f"elbow_{s}": u(60, 100) * RAD, f"sh_abd_{s}": u(0, 15) * RAD,
                  "head": rest["head"] + u(5, 15) * RAD}  # fmt: skip
    elif kind == "clasp":
        target = both("sh_abd", 8, 15) | both("elbow", 70, 95) | both("sh_flex", 5, 20)  # hands clasped in front
    elif kind == "fold":
        target = both("sh_flex", 30, 50) | both("elbow", 100, 125) | both("sh_abd", 5, 15)
    elif kind == "wave":  # arm up, the forearm swung side to side a few times
        up = {f"sh_flex_{s}": u(90, 140) * RAD, f"sh_abd_{s}": u(20, 45) * RAD, f"elbow_{s}": u(40, 80) * RAD}
        side = dict(up, **{f"sh_abd_{s}": up[f"sh_abd_{s}"] + u(12, 25) * RAD})
        swing = u(0.2, 0.35)
        waves = [Key(swing, 0.0, side), Key(swing, 0.0, up)] * int(rng.integers(2, 5))
        return [Key(move, 0.1, up), *waves, Key(move, 0.0, {n: rest[n] for n in up})]
    elif kind == "reach":  # for a cup, a phone, a door handle
        target = {f"sh_flex_{s}": u(35, 75) * RAD, f"elbow_{s}": u(10, 40) * RAD, "lean": rest["lean"] + u(5, 25) * RAD}
    elif kind == "stretch":
        target = both("sh_flex", 140, 170) | both("elbow", 5, 30) | {"lean": rest["lean"] - u(2, 8) * RAD}
    else:  # point
        target = {f"sh_flex_{s}": u(60, 95) * RAD, f"elbow_{s}": u(0, 20) * RAD, f"sh_abd_{s}": u(0, 30) * RAD}
        move = u(0.25, 0.5)
    return [Key(move, hold, target), Key(move, 0.0, {n: rest[n] for n in target})]


def _knock(
    rest: dict, d: str, affect: str, k: float, rng: np.random.Generator, habit: dict, variant: dict
) -> list[Key]:
    strength = (1.0 + k * (STRENGTH[affect] - 1.0)) * rng.uniform(0.75, 1.25)
    counts = KNOCKS[affect if rng.random() < min(k, 1.0) else "neutral"]
    way = str(rng.choice(list(KNOCK_WAYS), p=habit["knock"]))
    height = (habit["knock_height"] + rng.uniform(-10, 10)) * RAD
    elbow = rng.uniform(70, 115) * RAD
    raised = {f"sh_flex_{d}": height, f"sh_abd_{d}": rng.uniform(5, 20) * RAD, f"elbow_{d}": elbow,
              "lean": rest["lean"] + rng.uniform(0, 6) * RAD, "twist": rng.uniform(-6, 6) * RAD}  # fmt: skip
    knock_move = rng.uniform(0.07, 0.13)
    if way == "fist":  # the side of the fist, struck down from the shoulder
        raised |= {f"sh_flex_{d}": height + 15 * RAD, f"elbow_{d}": rng.uniform(100, 130) * RAD}
        hit = dict(raised, **{f"sh_flex_{d}": raised[f"sh_flex_{d}"] - 14 * strength * RAD})
        knock_move *= 1.3
    elif way == "palm":  # a flat hand slapped against the door, the arm almost straight
        raised |= {f"sh_flex_{d}": height - 5 * RAD, f"elbow_{d}": rng.uniform(15, 40) * RAD}
        hit = dict(
            raised, **{f"sh_flex_{d}": height + 3 * strength * RAD, f"elbow_{d}": raised[f"elbow_{d}"] - 8 * RAD}
        )
    else:  # knuckles, also on a low hatch or a car window, or with the other hand on the door frame
        if way == "low":
            bend = rng.uniform(8, 20) * RAD
            raised |= {f"sh_flex_{d}": rng.uniform(25, 50) * RAD, "lean": rest["lean"] + rng.uniform(18, 35) * RAD,
                       "knee_l": rest["knee_l"] + bend, "knee_r": rest["knee_r"] + bend,
                       "hip_flex_l": 0.6 * bend, "hip_flex_r": 0.6 * bend}  # fmt: skip
        elif way == "frame":
            o = _other(d)
            raised |= {f"sh_flex_{o}": rng.uniform(95, 130) * RAD, f"sh_abd_{o}": rng.uniform(25, 45) * RAD,
                       f"elbow_{o}": rng.uniform(30, 70) * RAD}  # fmt: skip
        hit = dict(raised, **{f"elbow_{d}": raised[f"elbow_{d}"] - 16 * strength * RAD,
                              f"sh_flex_{d}": raised[f"sh_flex_{d}"] + 5 * strength * RAD})  # fmt: skip
    keys = [Key(rng.uniform(0.5, 0.9), rng.uniform(0.05, 0.3), raised)]
    bursts = int(rng.choice([1, 2, 3], p=[0.3, 0.4, 0.3]))
    variant.update(kind=way, bursts=bursts, height_deg=round(height / RAD, 1))
    for burst in range(bursts):
        for _ in range(int(rng.integers(*counts))):
            keys += [Key(knock_move, 0.02, hit), Key(knock_move * 1.2, rng.uniform(0.02, 0.1), raised)]
        if burst + 1 < bursts:  # wait at the door, arm half lowered
            half = {n: rest[n] + 0.5 * (v - rest[n]) for n, v in raised.items()}
            keys += [Key(0.4, rng.uniform(0.4, 1.5), half), Key(0.3, 0.05, raised)]
    return keys + [Key(0.0, rng.uniform(0.1, 0.5), {})]


# how a body bends to take something from below: squat (knees and hips), stoop (the back, knees
# nearly straight) or from the side (one hand, turned and bent sideways): lean, hip and knee, degrees
BENDS = {"squat": (62, 38, 65), "stoop": (80, 50, 15), "side": (45, 30, 45)}
DEPTHS = {"floor": (0.8, 1.0), "chair": (0.45, 0.65), "table": (0.12, 0.3)}  # share of the deepest bend


def _bend_down(rest: dict, way: str, depth: float, hands: str, rng: np.random.Generator) -> dict:
    """The pose that reaches ``hands`` down to something ``depth`` of the way to the floor."""
    lean, hip, knee = BENDS[way]
    down = {"lean": rest["lean"] + lean * depth * RAD, "head": rest["head"] - 10 * depth * RAD}
    for s in "lr":
        down[f"hip_flex_{s}"] = hip * depth * RAD
        down[f"knee_{s}"] = rest[f"knee_{s}"] + knee * depth * rng.uniform(0.7, 1.2) * RAD
    for s in hands:
        down[f"sh_flex_{s}"] = (10 + (1 - depth) * 45) * RAD
        down[f"elbow_{s}"] = rng.uniform(5, 25) * RAD
    return down


def _at_chest(rest: dict, hands: str, rng: np.random.Generator, flex: tuple, elbow: tuple) -> dict:
    """Standing up again with ``hands`` holding something at the chest (shoulder flexion and
    elbow ranges in degrees)."""
    pose = {"lean": rest["lean"] + rng.uniform(0, 5) * RAD, "head": rest["head"]}
    for s in "lr":
        pose[f"hip_flex_{s}"] = 2 * RAD
        pose[f"knee_{s}"] = rest[f"knee_{s}"] + 2 * RAD
    for s in hands:
        pose[f"sh_flex_{s}"] = rng.uniform(*flex) * RAD
        pose[f"elbow_{s}"] = rng.uniform(*elbow) * RAD
    return pose


def _pick_up(rest: dict, hands: str, rng: np.random.Generator, habit: dict, variant: dict) -> list[Key]:
    """Bending to pick the ball up from the floor, a chair or a table and standing up with it at
    the chest, as a lift begins: some people throw what they have just picked up."""
    source = str(rng.choice(list(LIFT_FROM), p=habit["lift"]))
    way = str(rng.choice(list(LIFTS), p=habit["lift_way"]))
    down = _bend_down(rest, way, rng.uniform(*DEPTHS[source]), hands, rng)
    up = _at_chest(rest, hands, rng, (20, 45), (70, 100))
    variant["pickup"] = source
    return [
        Key(rng.uniform(0.8, 1.2), rng.uniform(0.2, 0.5), down),
        Key(rng.uniform(0.8, 1.2), rng.uniform(0.1, 0.4), up),
    ]


def _lift(rest: dict, d: str, affect: str, k: float, rng: np.random.Generator, habit: dict, variant: dict) -> list[Key]:
    source = rng.choice(list(LIFT_FROM), p=habit["lift"])
    way = str(rng.choice(list(LIFTS), p=habit["lift_way"]))
    depth = rng.uniform(*DEPTHS[source])
    hands = d if way == "side" or rng.random() >= habit["two_hands"] else "lr"
    overhead = rng.random() < habit["overhead"]
    variant.update(kind=way, source=source, overhead=bool(overhead), hand="both" if hands == "lr" else d)
    down = _bend_down(rest, way, depth, hands, rng)
    reach = down[f"sh_flex_{hands[0]}"]
    if way == "side":
        down |= {"twist": -_sign(d) * rng.uniform(25, 45) * RAD, "side": -_sign(d) * rng.uniform(10, 20) * RAD,
                 f"sh_abd_{d}": rng.uniform(20, 40) * RAD}  # fmt: skip
    for s in set("lr") - set(hands):  # the free hand steadies itself on the thigh
        down[f"sh_flex_{s}"] = 0.6 * reach
        down[f"elbow_{s}"] = rng.uniform(15, 40) * RAD
    carry = _at_chest(rest, hands, rng, (25, 50), (75, 105))
    for s in set("lr") - set(hands):
        carry[f"sh_flex_{s}"] = rest[f"sh_flex_{s}"]
        carry[f"elbow_{s}"] = rest[f"elbow_{s}"]
    if way == "side":
        carry |= {"twist": 0.0, "side": 0.0, f"sh_abd_{d}": rest[f"sh_abd_{d}"]}
    shelf = rng.uniform(140, 170) * RAD if overhead else rng.uniform(35, 110) * RAD
    place = {"lean": rest["lean"] + (rng.uniform(5, 20) if shelf < 60 * RAD else rng.uniform(-6, 4)) * RAD}
    for s in hands:
        place[f"sh_flex_{s}"] = shelf
        place[f"elbow_{s}"] = rng.uniform(10, 35 if overhead else 60) * RAD
    back = {n: rest[n] for n in place if n != "lean"}
    return [
        Key(rng.uniform(0.9, 1.4), rng.uniform(0.2, 0.6), down),
        Key(rng.uniform(1.0, 1.4), rng.uniform(0.3, 1.0), carry),
        Key(rng.uniform(0.6, 1.0), rng.uniform(0.2, 0.6), place),
        Key(0.6, 0.0, back),
    ]


def _throw(
    rest: dict, d: str, affect: str, k: float, rng: np.random.Generator, habit: dict, variant: dict
) -> list[Key]:
    o, sign = _other(d), _sign(d)
    kind = str(rng.choice(list(THROWS), p=habit["throw"]))
    variant.update(kind=kind, **({"hand": "both"} if kind in ("chest", "throw-in") else {}))
    w = rng.uniform(0.6, 1.2)  # wind-up size
    f = rng.uniform(0.5, 1.2)  # follow-through size
    if kind == "overarm":
        wind = {f"sh_flex_{d}": (90 + 60 * w) * RAD, f"sh_abd_{d}": (20 + 15 * w) * RAD, f"elbow_{d}": rng.uniform(80, 110) * RAD,
                "twist": -25 * w * sign * RAD, f"sh_flex_{o}": 55 * w * RAD, f"elbow_{o}": 40 * RAD, "lean": -6 * w * RAD}  # fmt: skip
        release = {f"sh_flex_{d}": rng.uniform(25, 50) * RAD, f"sh_abd_{d}": 15 * RAD, f"elbow_{d}": 12 * RAD,
                   "twist": 25 * sign * RAD, "lean": 18 * f * RAD, f"sh_flex_{o}": -5 * RAD, f"elbow_{o}": 30 * RAD}  # fmt: skip
        follow = {f"sh_flex_{d}": 10 * RAD, "lean": 22 * f * RAD}
    elif kind == "sidearm":
        wind = {f"sh_flex_{d}": -(10 + 20 * w) * RAD, f"sh_abd_{d}": rng.uniform(70, 90) * RAD, f"elbow_{d}": rng.uniform(40, 70) * RAD,
                "twist": -30 * w * sign * RAD, "lean": 2 * RAD}  # fmt: skip
        release = {
            f"sh_flex_{d}": 70 * RAD,
            f"sh_abd_{d}": 75 * RAD,
            f"elbow_{d}": 20 * RAD,
            "twist": 25 * sign * RAD,
            "lean": 8 * f * RAD,
        }
        follow = {
            f"sh_flex_{d}": 90 * RAD,
            f"sh_abd_{d}": 40 * f * RAD,
            "twist": 30 * f * sign * RAD,
            "lean": 10 * f * RAD,
        }
    elif kind == "dart":  # the upper arm held up, one flick of the forearm
        wind = {f"sh_flex_{d}": rng.uniform(85, 105) * RAD, f"sh_abd_{d}": rng.uniform(5, 20) * RAD,
                f"elbow_{d}": rng.uniform(115, 140) * RAD, "twist": -8 * w * sign * RAD}  # fmt: skip
        release = {f"sh_flex_{d}": rng.uniform(80, 100) * RAD, f"elbow_{d}": rng.uniform(15, 35) * RAD,
                   "lean": rest["lean"] + 4 * f * RAD, "twist": 5 * sign * RAD}  # fmt: skip
        follow = {f"sh_flex_{d}": rng.uniform(60, 80) * RAD, f"elbow_{d}": rng.uniform(10, 25) * RAD}
    elif kind in ("chest", "throw-in"):  # two hands: a chest pass, or overhead as at a throw-in
        up = kind == "throw-in"
        wind = {"lean": rest["lean"] + (-12 * w if up else -3) * RAD}
        release = {"lean": rest["lean"] + (14 if up else 10) * f * RAD}
        follow = {"lean": rest["lean"] + (18 if up else 6) * f * RAD}
        for s in "lr":
            wind |= {f"sh_flex_{s}": rng.uniform(*((155, 175) if up else (25, 40))) * RAD,
                     f"elbow_{s}": rng.uniform(*((80, 115) if up else (115, 135))) * RAD,
                     f"sh_abd_{s}": rng.uniform(10, 25) * RAD}  # fmt: skip
            release |= {f"sh_flex_{s}": rng.uniform(*((95, 115) if up else (80, 95))) * RAD,
                        f"elbow_{s}": rng.uniform(5, 25) * RAD}  # fmt: skip
            follow |= {f"sh_flex_{s}": rng.uniform(60, 80) * RAD, f"elbow_{s}": 20 * RAD}
    elif kind == "toss":  # a gentle underarm toss, no bend
        wind = {f"sh_flex_{d}": -rng.uniform(10, 20) * w * RAD, f"elbow_{d}": rng.uniform(15, 30) * RAD}
        release = {f"sh_flex_{d}": rng.uniform(35, 60) * RAD, f"elbow_{d}": rng.uniform(15, 35) * RAD}
        follow = {f"sh_flex_{d}": rng.uniform(50, 70) * f * RAD}
    elif kind == "backhand":  # a frisbee: the arm across the body, then out
        wind = {f"sh_flex_{d}": rng.uniform(50, 70) * RAD, f"sh_abd_{d}": -rng.uniform(25, 40) * RAD,
                f"elbow_{d}": rng.uniform(90, 120) * RAD, "twist": 20 * w * sign * RAD}  # fmt: skip
        release = {f"sh_flex_{d}": rng.uniform(75, 90) * RAD, f"sh_abd_{d}": rng.uniform(50, 75) * RAD,
                   f"elbow_{d}": rng.uniform(10, 25) * RAD, "twist": -20 * sign * RAD}  # fmt: skip
        follow = {f"sh_abd_{d}": rng.uniform(80, 95) * RAD, f"sh_flex_{d}": 70 * RAD}
    else:  # underarm: bend, swing back, swing through
        bend = rng.uniform(10, 25) * RAD
        wind = {f"sh_flex_{d}": -35 * w * RAD, f"elbow_{d}": rng.uniform(10, 25) * RAD, "lean": rest["lean"] + rng.uniform(10, 20) * RAD,
                "knee_l": rest["knee_l"] + bend, "knee_r": rest["knee_r"] + bend, "hip_flex_l": 0.5 * bend, "hip_flex_r": 0.5 * bend}  # fmt: skip
        release = {f"sh_flex_{d}": rng.uniform(70, 100) * RAD, f"elbow_{d}": rng.uniform(10, 20) * RAD, "lean": rest["lean"] + 5 * RAD,
                   "knee_l": rest["knee_l"], "knee_r": rest["knee_r"], "hip_flex_l": 0.0, "hip_flex_r": 0.0}  # fmt: skip
        follow = {f"sh_flex_{d}": (100 + 25 * f) * RAD, "lean": rest["lean"]}
    keys = [
        Key(rng.uniform(0.7, 1.1), rng.uniform(0.1, 0.35), wind),
        Key(rng.uniform(0.18, 0.28), 0.05, release),
        Key(rng.uniform(0.25, 0.4), rng.uniform(0.3, 0.7), follow),
    ]
    if rng.random() < habit["pickup"]:
        keys = _pick_up(rest, "lr" if kind in ("chest", "throw-in") else d, rng, habit, variant) + keys
    return keys


__all__ = ["KNOCK_WAYS", "LIFTS", "LIFT_FROM", "THROWS", "affect_intensity", "arm_action", "intensity"]
