"""Skeletons: joint names, parents, bones and the left/right mirror map.

Joint order is the order of the ``J`` axis of every positions array (see docs/conventions.md).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from motionsynth.core.errors import LabelError

CONTACT_HEIGHT = 0.05  # metres above the lowest ankle: a foot on the ground (foot skating, and training's loss.contact)
# metres: the lower wrist this close to the ground is a bend (a lift, a pick-up; training's loss.posture)
BEND_HEIGHT = 0.6


@dataclass(frozen=True)
class Skeleton:
    """A kinematic tree over ``J`` joints.

    ``parents[j]`` is the index of joint ``j``'s parent, ``-1`` for the root. ``mirror[j]`` is
    the joint that ``j`` becomes when left and right are swapped (itself on the midline).
    """

    name: str
    joint_names: tuple[str, ...]
    parents: tuple[int, ...]
    mirror: tuple[int, ...]
    bones: tuple[tuple[int, int], ...] = field(init=False)

    def __post_init__(self) -> None:
        count = len(self.joint_names)
        if len(self.parents) != count or len(self.mirror) != count:
            raise ValueError(
                f"skeleton {self.name!r}: {count} joint names but {len(self.parents)} parents "
                f"and {len(self.mirror)} mirror entries"
            )
        if len(set(self.joint_names)) != count:
            raise ValueError(f"skeleton {self.name!r}: joint names repeat")
        if self.parents.count(-1) != 1 or any(not -1 <= p < count for p in self.parents):
            raise ValueError(f"skeleton {self.name!r}: parents must name one root (-1) and valid joints")
        for j in range(count):  # walking up from any joint must reach the root
            seen, k = set(), j
            while k != -1:
                if k in seen:
                    raise ValueError(f"skeleton {self.name!r}: parents form a cycle at joint {j}")
                seen.add(k)
                k = self.parents[k]
        if sorted(self.mirror) != list(range(count)) or any(self.mirror[self.mirror[j]] != j for j in range(count)):
            raise ValueError(f"skeleton {self.name!r}: mirror map must be an involution")
        bones = tuple((p, j) for j, p in enumerate(self.parents) if p >= 0)
        object.__setattr__(self, "bones", bones)

    @property
    def num_joints(self) -> int:
        return len(self.joint_names)

    @property
    def ankles(self) -> list[int]:
        """Indices of ``left_ankle`` and ``right_ankle`` where the skeleton has them (foot
        contact and skating are measured on these)."""
        return [self.joint_names.index(n) for n in ("left_ankle", "right_ankle") if n in self.joint_names]

    @property
    def wrists(self) -> list[int]:
        """Indices of ``left_wrist`` and ``right_wrist`` where the skeleton has them (a bend is
        measured on these)."""
        return [self.joint_names.index(n) for n in ("left_wrist", "right_wrist") if n in self.joint_names]

    def index(self, joint_name: str) -> int:
        """Index of a joint by name; a :class:`LabelError` lists the valid names."""
        try:
            return self.joint_names.index(joint_name)
        except ValueError:
            raise LabelError(
                f"skeleton {self.name!r} has no joint {joint_name!r}; valid joints: {', '.join(self.joint_names)}"
            ) from None

    def to_dict(self) -> dict:
        return {
            "name": self.name,
            "joint_names": list(self.joint_names),
            "parents": list(self.parents),
            "mirror": list(self.mirror),
        }

    @classmethod
    def from_dict(cls, data: dict) -> Skeleton:
        return cls(
            name=str(data["name"]),
            joint_names=tuple(str(n) for n in data["joint_names"]),
            parents=tuple(int(p) for p in data["parents"]),
            mirror=tuple(int(m) for m in data["mirror"]),
        )


_BML_NAMES = (
    "head", "neck",
    "left_shoulder", "left_elbow", "left_wrist",
    "right_shoulder", "right_elbow", "right_wrist",
    "pelvis",
    "left_hip", "left_knee", "left_ankle",
    "right_hip", "right_knee", "right_ankle",
)  # fmt: skip

# The Body Movement Library's 15 joints in file order, rooted at the neck (the joint the head,
# both arms and the trunk hang from); the bone list does not depend on the choice of root.
BML15 = Skeleton(
    name="bml15",
    joint_names=_BML_NAMES,
    parents=(1, -1, 1, 2, 3, 1, 5, 6, 1, 8, 9, 10, 8, 12, 13),
    mirror=(0, 1, 5, 6, 7, 2, 3, 4, 8, 12, 13, 14, 9, 10, 11),
)

SKELETONS: dict[str, Skeleton] = {"bml15": BML15}


def get_skeleton(name: str) -> Skeleton:
    """A built-in skeleton by name; a :class:`LabelError` lists the known names."""
    try:
        return SKELETONS[name]
    except KeyError:
        raise LabelError(f"unknown skeleton {name!r}; known skeletons: {', '.join(SKELETONS)}") from None


def bone_lengths(positions: np.ndarray, bones) -> np.ndarray:
    """(..., J, 3) -> (..., S) lengths of ``bones`` ((parent, child) pairs)."""
    parents, children = [a for a, _ in bones], [b for _, b in bones]
    return np.linalg.norm(positions[..., children, :] - positions[..., parents, :], axis=-1)


def set_bone_lengths(positions: np.ndarray, skeleton: Skeleton, lengths: np.ndarray) -> np.ndarray:
    """Positions (..., J, 3) with every bone rescaled along its own direction to ``lengths``
    (..., S) (in ``skeleton.bones`` order, broadcast over frames), walking out from the root,
    which stays where it is. Bone directions, hence joint angles, are kept."""
    out = np.array(positions, dtype=np.float64, copy=True)
    source = np.asarray(positions, dtype=np.float64)
    lengths = np.asarray(lengths, dtype=np.float64)
    index = {child: i for i, (_, child) in enumerate(skeleton.bones)}
    depth = {j: _depth(skeleton.parents, j) for j in range(skeleton.num_joints)}
    for child in sorted(index, key=depth.get):
        parent = skeleton.parents[child]
        vector = source[..., child, :] - source[..., parent, :]
        norm = np.maximum(np.linalg.norm(vector, axis=-1, keepdims=True), 1e-9)
        out[..., child, :] = out[..., parent, :] + vector / norm * lengths[..., index[child], None]
    return out


def _depth(parents: tuple[int, ...], joint: int) -> int:
    depth = 0
    while parents[joint] >= 0:
        joint, depth = parents[joint], depth + 1
    return depth


def angle_triplets(skeleton) -> list[tuple[int, int, int]]:
    """(a, joint, b) for every joint between two bones: the angle at ``joint`` between its
    bones to ``a`` and ``b`` (elbows, knees, shoulders, hips, the neck between head and pelvis)."""
    neighbours = {j: [] for j in range(skeleton.num_joints)}
    for parent, child in skeleton.bones:
        neighbours[parent].append(child)
        neighbours[child].append(parent)
    out = []
    for joint, near in neighbours.items():
        for i in range(len(near)):
            for k in range(i + 1, len(near)):
                out.append((near[i], joint, near[k]))
    return out
