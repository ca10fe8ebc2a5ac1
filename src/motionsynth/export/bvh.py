"""BVH export: joint positions turned into rotations (inverse kinematics).

The hierarchy is the skeleton's own tree re-rooted at the pelvis, with the motion's mean bone
lengths as offsets along the bones' directions in frame 0 (so frame 0 is the rest pose).
A joint with one child rotates to point its bone at the child. Where a joint has several
children (pelvis, neck), each child hangs from a zero-offset helper joint named
``<joint>.<child>`` that carries that bone's rotation, because one rotation cannot point
several bones whose angles to each other change. Twist: each bone's rotation is the shortest
arc from its rest direction to its current one (no twist about the bone), which positions
alone cannot tell.

Bone lengths: by default (``rigid=False``) every non-root joint below a bone also carries
position channels holding that frame's bone length along its rest direction, so forward
kinematics of the file gives every joint back exactly even where the motion's bones stretch
(generated motion does, by a few per cent). ``rigid=True`` writes rotations only with mean bone
lengths, as engines that need a fixed skeleton expect: exact for rigid bones; otherwise each
joint moves by its bones' length deviations from the mean.
Units: centimetres, Y up (BVH convention); read back with ``unit_scale=0.01``.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
from scipy.spatial.transform import Rotation

from motionsynth.core.atomic import write_bytes_atomic
from motionsynth.core.errors import MotionsynthError
from motionsynth.core.motion import Motion
from motionsynth.formats.bvh import Y_UP_TO_Z_UP

CENTIMETRES = 100.0
EULER = "ZXY"  # channels "Zrotation Xrotation Yrotation": R = Rz Rx Ry


def _children(parents: tuple[int, ...], root: int) -> dict[int, list[int]]:
    """Adjacency of the tree re-rooted at ``root``."""
    neighbours: dict[int, list[int]] = {j: [] for j in range(len(parents))}
    for j, p in enumerate(parents):
        if p >= 0:
            neighbours[j].append(p)
            neighbours[p].append(j)
    children, stack, seen = {j: [] for j in neighbours}, [root], {root}
    while stack:
        j = stack.pop()
        for k in sorted(neighbours[j]):
            if k not in seen:
                seen.add(k)
                children[j].append(k)
                stack.append(k)
    return children


def _shortest_arc(rest: np.ndarray, current: np.ndarray) -> Rotation:
    """Rotations taking unit vector ``rest`` (3,) to each of ``current`` (T, 3), no twist."""
    axis = np.cross(rest, current)
    sin = np.linalg.norm(axis, axis=-1)
    cos = np.clip(current @ rest, -1.0, 1.0)
    angle = np.arctan2(sin, cos)
    fallback = np.cross(rest, [1.0, 0, 0]) if abs(rest[0]) < 0.9 else np.cross(rest, [0, 1.0, 0])
    axis = np.where(sin[:, None] > 1e-12, axis / np.maximum(sin, 1e-12)[:, None], fallback / np.linalg.norm(fallback))
    return Rotation.from_rotvec(axis * angle[:, None])


def format_bvh(motion: Motion, rigid: bool = False) -> str:
    """The BVH text of ``motion``; see the module's docstring for ``rigid``."""
    s = motion.skeleton
    if "pelvis" not in s.joint_names:
        raise MotionsynthError(f"BVH export needs a 'pelvis' joint; skeleton {s.name!r} has none")
    positions = motion.positions.astype(np.float64) @ Y_UP_TO_Z_UP * CENTIMETRES  # Z up -> Y up, cm
    root = s.index("pelvis")
    children = _children(s.parents, root)
    frames = motion.num_frames
    lines, channels = ["HIERARCHY"], []

    def bone(a: int, b: int) -> tuple[np.ndarray, float, np.ndarray]:
        vectors = positions[:, b] - positions[:, a]
        lengths = np.linalg.norm(vectors, axis=-1)
        if (lengths < 1e-9).any():
            raise MotionsynthError(f"bone {s.joint_names[a]}-{s.joint_names[b]} has zero length in some frame")
        rest = vectors[0] / lengths[0]
        return rest, lengths, vectors / lengths[:, None]

    def emit(
        name: str, offset: np.ndarray, global_rotation: Rotation, parent_rotation: Rotation, depth: int, below,
        translation: np.ndarray | None = None,
    ) -> None:  # fmt: skip
        pad = "\t" * depth
        translation = positions[:, root] if depth == 0 else translation
        lines.append(f"{pad}JOINT {name}" if depth else f"ROOT {name}")
        lines.append(f"{pad}{{")
        lines.append(f"{pad}\tOFFSET {offset[0]:.6f} {offset[1]:.6f} {offset[2]:.6f}")
        moves = "Xposition Yposition Zposition " if translation is not None else ""
        lines.append(f"{pad}\tCHANNELS {6 if moves else 3} {moves}Zrotation Xrotation Yrotation")
        local = (parent_rotation.inv() * global_rotation).as_euler(EULER, degrees=True)
        channels.append((translation, local))
        below(depth + 1, global_rotation)
        lines.append(f"{pad}}}")

    def joint(j: int, offset: np.ndarray, parent_rotation: Rotation, depth: int, translation=None) -> None:
        kids = children[j]
        if len(kids) == 1:
            rest, _, current = bone(j, kids[0])
            rotation = _shortest_arc(rest, current)
        else:
            rotation = Rotation.identity(frames)

        def below(d: int, rotation_here: Rotation) -> None:
            if not kids:
                lines.extend(
                    [
                        "\t" * d + "End Site",
                        "\t" * d + "{",
                        "\t" * d + "\tOFFSET 0.000000 0.000000 0.000000",
                        "\t" * d + "}",
                    ]
                )
            for k in kids:
                rest, lengths, current = bone(j, k)
                # The parent's rotation takes ``rest`` onto the bone, so the local translation is
                # rest * that frame's length.
                moves = None if rigid else rest[None] * lengths[:, None]
                if len(kids) == 1:
                    joint(k, rest * lengths.mean(), rotation_here, d, moves)
                else:
                    helper = _shortest_arc(rest, current)
                    emit(f"{s.joint_names[j]}.{s.joint_names[k]}", np.zeros(3), helper, rotation_here, d,
                         lambda dd, rot, k=k, rest=rest, lengths=lengths, moves=moves:
                         joint(k, rest * lengths.mean(), rot, dd, moves))  # fmt: skip

        emit(s.joint_names[j], offset, rotation, parent_rotation, depth, below, translation)

    joint(root, np.zeros(3), Rotation.identity(frames), 0)
    columns = []
    for translation, euler in channels:
        if translation is not None:
            columns.append(translation)
        columns.append(euler)
    values = np.concatenate(columns, axis=1)
    lines += ["MOTION", f"Frames: {frames}", f"Frame Time: {1.0 / motion.fps:.8f}"]
    lines += [" ".join(f"{v:.6f}" for v in row) for row in values]
    return "\n".join(lines) + "\n"


def write_bvh(motion: Motion, path: str | Path, rigid: bool = False) -> None:
    write_bytes_atomic(Path(path), format_bvh(motion, rigid).encode())
