"""BVH (Biovision hierarchy): any hierarchy and channel order, forward kinematics to positions.

Reading converts at the edge (house rule 1): BVH is Y up by convention, motionsynth is Z up, so
positions are rotated by +90 degrees about X (Y -> Z, Z -> -Y); BVH carries no units, so a
metres-per-unit ``unit_scale`` comes from the caller or is inferred from stature (recorded in
``Motion.metadata``). See docs/formats.md.
"""

from __future__ import annotations

import re
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from motionsynth.core.errors import MotionFormatError
from motionsynth.core.motion import Motion
from motionsynth.core.skeleton import Skeleton
from motionsynth.formats.text import read_text

ROTATIONS = ("Xrotation", "Yrotation", "Zrotation")
POSITIONS = ("Xposition", "Yposition", "Zposition")
ASSUMED_STATURE_M = 1.70  # adult mean stature used when the scale must be inferred
# Drillis & Contini (1966): chin / skull-base level is about 0.87 of stature. Rigs whose head
# joint carries no head-top end site (CMU, many Mixamo exports) stop there.
HEAD_JOINT_FRACTION = 0.87
Y_UP_TO_Z_UP = np.array([[1.0, 0.0, 0.0], [0.0, 0.0, -1.0], [0.0, 1.0, 0.0]])


@dataclass
class BvhJoint:
    name: str
    parent: int
    offset: np.ndarray
    channels: list[str] = field(default_factory=list)
    end_sites: list[np.ndarray] = field(default_factory=list)


@dataclass
class BvhData:
    """A parsed BVH file: joints in file order (parents first) and the raw channel values."""

    joints: list[BvhJoint]
    frame_time: float
    values: np.ndarray  # (T, C) in file channel order

    @property
    def fps(self) -> float:
        return 1.0 / self.frame_time


class _Tokens:
    """Whitespace tokens with their line numbers, for messages that point at the line."""

    def __init__(self, lines: list[str], path: object) -> None:
        self.items = [(tok, n) for n, line in enumerate(lines, 1) for tok in line.split()]
        self.pos = 0
        self.path = path

    def line(self) -> int | None:
        if self.pos < len(self.items):
            return self.items[self.pos][1]
        return self.items[-1][1] if self.items else None

    def next(self, what: str) -> str:
        if self.pos >= len(self.items):
            raise MotionFormatError(self.path, f"file ends where {what} was expected", self.line())
        token = self.items[self.pos][0]
        self.pos += 1
        return token

    def expect(self, word: str) -> None:
        line = self.line()
        token = self.next(repr(word))
        if token != word:
            raise MotionFormatError(self.path, f"expected {word!r}, found {token!r}", line)

    def number(self, what: str) -> float:
        line = self.line()
        token = self.next(what)
        try:
            value = float(token)
        except ValueError:
            raise MotionFormatError(self.path, f"{what} must be a number, found {token!r}", line) from None
        if not np.isfinite(value):
            raise MotionFormatError(self.path, f"{what} is {token}", line)
        return value

    def peek(self) -> str | None:
        return self.items[self.pos][0] if self.pos < len(self.items) else None


def _parse_joint(tokens: _Tokens, joints: list[BvhJoint], name: str, parent: int) -> None:
    tokens.expect("{")
    tokens.expect("OFFSET")
    offset = np.array([tokens.number("OFFSET value") for _ in range(3)])
    joint = BvhJoint(name=name, parent=parent, offset=offset)
    index = len(joints)
    joints.append(joint)
    if tokens.peek() == "CHANNELS":
        tokens.next("CHANNELS")
        line = tokens.line()
        count = tokens.number("channel count")
        if count != int(count) or not 0 <= count <= 6:
            raise MotionFormatError(tokens.path, f"channel count must be 0 to 6, found {count:g}", line)
        for _ in range(int(count)):
            line = tokens.line()
            channel = tokens.next("a channel name")
            if channel not in ROTATIONS + POSITIONS:
                raise MotionFormatError(
                    tokens.path,
                    f"unknown channel {channel!r} in joint {name!r}; "
                    f"expected one of {', '.join(POSITIONS + ROTATIONS)}",
                    line,
                )
            joint.channels.append(channel)
    while True:
        line = tokens.line()
        word = tokens.next("'JOINT', 'End Site' or '}'")
        if word == "}":
            return
        if word == "JOINT":
            _parse_joint(tokens, joints, tokens.next("a joint name"), index)
        elif word == "End":
            tokens.expect("Site")
            tokens.expect("{")
            tokens.expect("OFFSET")
            joint.end_sites.append(np.array([tokens.number("OFFSET value") for _ in range(3)]))
            tokens.expect("}")
        else:
            raise MotionFormatError(tokens.path, f"expected 'JOINT', 'End Site' or '}}', found {word!r}", line)


def parse_bvh(text: str, path: object = "<text>") -> BvhData:
    """Parse BVH text; every malformation raises :class:`MotionFormatError` with a line."""
    lines = text.splitlines()
    motion_line = next((i for i, line in enumerate(lines) if line.strip() == "MOTION"), None)
    if motion_line is None:
        raise MotionFormatError(path, "no 'MOTION' section")
    tokens = _Tokens(lines[:motion_line], path)
    tokens.expect("HIERARCHY")
    joints: list[BvhJoint] = []
    if tokens.peek() != "ROOT":
        raise MotionFormatError(path, "empty hierarchy: expected 'ROOT'", tokens.line())
    while tokens.peek() == "ROOT":
        if joints:
            raise MotionFormatError(path, "more than one ROOT is not supported", tokens.line())
        tokens.next("ROOT")
        _parse_joint(tokens, joints, tokens.next("a joint name"), -1)
    if tokens.peek() is not None:
        raise MotionFormatError(
            path, f"unexpected {tokens.peek()!r} after the hierarchy (unbalanced braces?)", tokens.line()
        )
    frames, frame_time = _parse_motion_header(lines, motion_line, path)
    channel_count = sum(len(j.channels) for j in joints)
    values = _parse_frames(lines[motion_line + 3 :], frames, channel_count, path, motion_line + 4)
    return BvhData(joints=joints, frame_time=frame_time, values=values)


def _parse_motion_header(lines: list[str], at: int, path: object) -> tuple[int, float]:
    def field_value(offset: int, label: str) -> str:
        number = at + offset
        if number >= len(lines) or not lines[number].strip().startswith(label):
            raise MotionFormatError(path, f"expected '{label}' after MOTION", number + 1)
        return lines[number].split(":", 1)[1].strip()

    frames_text, time_text = field_value(1, "Frames:"), field_value(2, "Frame Time:")
    try:
        frames, frame_time = int(frames_text), float(time_text)
    except ValueError:
        raise MotionFormatError(path, "'Frames:' must be an integer and 'Frame Time:' a number", at + 2) from None
    if frames < 1 or not (np.isfinite(frame_time) and frame_time > 0):
        raise MotionFormatError(path, f"need Frames >= 1 and Frame Time > 0, got {frames} and {frame_time}", at + 2)
    return frames, frame_time


def _parse_frames(lines: list[str], frames: int, channels: int, path: object, first: int) -> np.ndarray:
    rows = [line for line in lines if line.strip()]
    if len(rows) < frames:
        raise MotionFormatError(path, f"'Frames: {frames}' but only {len(rows)} frame lines follow")
    values = np.empty((frames, channels))
    for i, line in enumerate(rows[:frames]):
        tokens = line.split()
        if len(tokens) != channels:
            raise MotionFormatError(
                path, f"frame {i + 1} has {len(tokens)} values, the hierarchy declares {channels} channels", first + i
            )
        try:
            values[i] = [float(t) for t in tokens]
        except ValueError:
            raise MotionFormatError(path, f"frame {i + 1} holds a value that is not a number", first + i) from None
    if not np.isfinite(values).all():
        frame = int(np.flatnonzero(~np.isfinite(values).all(axis=1))[0])
        raise MotionFormatError(path, f"frame {frame + 1} holds NaN or Inf", first + frame)
    return values


def _axis_rotation(axis: str, degrees: np.ndarray) -> np.ndarray:
    """(T, 3, 3) rotation matrices about one axis."""
    radians = np.deg2rad(degrees)
    c, s = np.cos(radians), np.sin(radians)
    one, zero = np.ones_like(c), np.zeros_like(c)
    rows = {
        "X": ((one, zero, zero), (zero, c, -s), (zero, s, c)),
        "Y": ((c, zero, s), (zero, one, zero), (-s, zero, c)),
        "Z": ((c, -s, zero), (s, c, zero), (zero, zero, one)),
    }[axis]
    return np.stack([np.stack(row, axis=-1) for row in rows], axis=-2)


def forward_kinematics(data: BvhData) -> tuple[np.ndarray, np.ndarray]:
    """Joint and end-site positions in file units, BVH axes.

    Rotation channels compose in the order listed (``Z Y X`` means R = Rz Ry Rx, the BVH
    convention); position channels replace the matching offset component.

    Returns:
        joints: (T, J, 3); end_sites: (T, E, 3), end sites in file order.
    """
    frames = data.values.shape[0]
    rotations = np.empty((len(data.joints), frames, 3, 3))
    positions = np.empty((frames, len(data.joints), 3))
    sites = []
    column = 0
    for j, joint in enumerate(data.joints):
        local_rotation = np.broadcast_to(np.eye(3), (frames, 3, 3))
        translation = np.broadcast_to(joint.offset, (frames, 3)).copy()
        for channel in joint.channels:
            values = data.values[:, column]
            column += 1
            if channel in ROTATIONS:
                local_rotation = local_rotation @ _axis_rotation(channel[0], values)
            else:
                translation[:, POSITIONS.index(channel)] = values
        if joint.parent < 0:
            rotations[j] = local_rotation
            positions[:, j] = translation
        else:
            parent_rotation = rotations[joint.parent]
            rotations[j] = parent_rotation @ local_rotation
            positions[:, j] = positions[:, joint.parent] + np.einsum("tij,tj->ti", parent_rotation, translation)
        for site in joint.end_sites:
            sites.append(positions[:, j] + rotations[j] @ site)
    end_sites = np.stack(sites, axis=1) if sites else np.zeros((frames, 0, 3))
    return positions, end_sites


def rest_stature(data: BvhData, up: int = 1) -> float:
    """Estimated stature (file units, along axis ``up``) of the offsets-only pose.

    Lowest to highest point; when the highest point is a joint rather than a head-top end
    site standing clear of it, that joint is taken to be at chin level (0.87 of stature).
    """
    joints, sites = _rest_positions(data)
    heights = np.concatenate([joints[:, up], sites[:, up]])
    span = float(heights.max() - heights.min())
    top_joint = float(joints[:, up].max() - heights.min())
    head_top_present = sites.size and float(sites[:, up].max() - heights.min()) > 1.05 * top_joint
    return span if head_top_present else top_joint / HEAD_JOINT_FRACTION


def _rest_positions(data: BvhData) -> tuple[np.ndarray, np.ndarray]:
    joints = []
    sites = []
    for joint in data.joints:
        base = np.zeros(3) if joint.parent < 0 else joints[joint.parent]
        position = base + (joint.offset if joint.parent >= 0 else np.zeros(3))
        joints.append(position)
        sites.extend(position + s for s in joint.end_sites)
    return np.array(joints), np.array(sites).reshape(-1, 3)


def mirror_map(names: list[str]) -> tuple[int, ...]:
    """Left/right partner of each joint by name (Left/Right, L/R prefixes); self if none."""
    swaps = (("Left", "Right"), ("left", "right"), ("L", "R"), ("l", "r"))
    index = {n: i for i, n in enumerate(names)}
    partner = list(range(len(names)))
    for i, name in enumerate(names):
        for a, b in swaps:
            for x, y in ((a, b), (b, a)):
                candidates = [name.replace(x, y, 1)] if x in name else []
                for candidate in candidates:
                    j = index.get(candidate)
                    if j is not None and j != i and partner[j] == j and partner[i] == i:
                        partner[i], partner[j] = j, i
    return tuple(partner)


# Xia et al. (2015) style data set: <style>_<content>_<clip>.bvh, one actor.
XIA_CONTENT = {1: "walk", 13: "run", 16: "jump", 18: "punch"}
_XIA_NAME = re.compile(r"^(?P<style>[a-z]+)_(?P<content>\d+)_(?P<clip>\d+)$")


def parse_xia_name(path: str | Path) -> dict | None:
    """Labels from a Xia style-data-set file name, or None when the name is not one.

    The style (angry, depressed, neutral, old, sexy, ...) is stored as ``affect`` so that the
    same control fields serve both data sets; the content index becomes ``action``.
    """
    match = _XIA_NAME.match(Path(path).stem)
    if not match or int(match["content"]) not in XIA_CONTENT:
        return None
    return {"action": XIA_CONTENT[int(match["content"])], "affect": match["style"], "clip": int(match["clip"])}


def read_bvh(path: str | Path, *, unit_scale: float | None = None, up_axis: str = "y") -> Motion:
    """Read a BVH file into a Motion on its own skeleton (metres, Z up).

    Args:
        unit_scale: metres per file unit; None infers it from the rest pose's height, taken as
            a 1.70 m stature, and records that in ``metadata["unit_scale_source"]``.
        up_axis: ``"y"`` (the BVH convention) or ``"z"`` for files already Z up.
    """
    path = Path(path)
    text = read_text(path)
    data = parse_bvh(text, path)
    joints, _ = forward_kinematics(data)
    if up_axis == "y":
        joints = joints @ Y_UP_TO_Z_UP.T
    elif up_axis != "z":
        raise MotionFormatError(path, f"up_axis must be 'y' or 'z', got {up_axis!r}")
    if unit_scale is None:
        stature = rest_stature(data, up=1 if up_axis == "y" else 2)
        if stature <= 0:
            raise MotionFormatError(path, "cannot infer a unit scale: the rest pose has no height; pass unit_scale")
        unit_scale = ASSUMED_STATURE_M / stature
        scale_source = f"inferred: rest-pose stature taken as {ASSUMED_STATURE_M} m"
    else:
        if not (np.isfinite(unit_scale) and unit_scale > 0):
            raise MotionFormatError(path, f"unit_scale must be a positive number, got {unit_scale}")
        scale_source = "given"
    names = [j.name for j in data.joints]
    skeleton = Skeleton(
        name=f"bvh:{len(names)}",
        joint_names=tuple(names),
        parents=tuple(j.parent for j in data.joints),
        mirror=mirror_map(names),
    )
    metadata = {"unit_scale": float(unit_scale), "unit_scale_source": scale_source}
    xia = parse_xia_name(path)
    if xia:
        metadata["clip"] = xia.pop("clip")
    return Motion(
        positions=joints * unit_scale,
        fps=data.fps,
        skeleton=skeleton,
        labels=xia or {},
        subject="xia" if xia else None,
        source=str(path),
        metadata=metadata,
    )
