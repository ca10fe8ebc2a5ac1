"""Mapping skeletons of common rigs (CMU's BVH and ASF, Mixamo, SMPL-style names) onto bml15.

Each bml15 joint lists candidate source names in priority order, compared after
normalisation (lower case, a ``prefix:`` such as ``mixamorig:`` dropped, and ``_ - . space``
removed). Order matters: CMU and Mixamo call the clavicle ``LeftShoulder`` and the shoulder
joint ``LeftArm``, so ``leftarm`` is tried before any ``shoulder`` name. The table is printed
in docs/formats.md.
"""

from __future__ import annotations

import re

from motionsynth.core.errors import LabelError
from motionsynth.core.motion import Motion
from motionsynth.core.skeleton import BML15

_SIDE = {  # the last names are CMU's ASF bones, each a joint at its start (formats/asfamc.py)
    "shoulder": ("{s}arm", "{s}upperarm", "{s}shoulder", "{s}humerus"),
    "elbow": ("{s}forearm", "{s}lowerarm", "{s}elbow", "{s}radius"),
    "wrist": ("{s}hand", "{s}wrist"),
    "hip": ("{s}upleg", "{s}upperleg", "{s}thigh", "{s}hip", "{s}femur"),
    "knee": ("{s}leg", "{s}lowerleg", "{s}shin", "{s}knee", "{s}tibia"),
    "ankle": ("{s}foot", "{s}ankle"),
}


def _candidates() -> dict[str, tuple[str, ...]]:
    table: dict[str, tuple[str, ...]] = {
        "head": ("head",),
        "neck": ("neck", "neck1", "spine3", "lowerneck"),
        "pelvis": ("hips", "pelvis", "hip", "root"),
    }
    for side, prefixes in (("left", ("left", "l")), ("right", ("right", "r"))):
        for joint, patterns in _SIDE.items():
            table[f"{side}_{joint}"] = tuple(p.format(s=s) for s in prefixes for p in patterns)
    return table


BML15_CANDIDATES = _candidates()


def normalise_joint_name(name: str) -> str:
    return re.sub(r"[\s_\-.]", "", name.split(":")[-1]).lower()


def map_to_bml15(motion: Motion) -> Motion:
    """Pick the bml15 joints out of a motion on another skeleton.

    Returns a Motion on :data:`BML15` with ``metadata["joint_map"]`` naming the source joint of
    each bml15 joint. Raises :class:`LabelError` naming every joint it could not find.
    """
    if motion.skeleton.joint_names == BML15.joint_names:
        return motion
    names = {normalise_joint_name(n): i for i, n in enumerate(motion.skeleton.joint_names)}
    chosen: dict[str, int] = {}
    missing = []
    for joint in BML15.joint_names:
        index = next((names[c] for c in BML15_CANDIDATES[joint] if c in names), None)
        if index is None:
            missing.append(f"{joint} (tried {', '.join(BML15_CANDIDATES[joint])})")
        else:
            chosen[joint] = index
    if missing:
        raise LabelError(f"{motion.source or 'motion'}: cannot map onto bml15; no joint for " + "; ".join(missing))
    order = [chosen[j] for j in BML15.joint_names]
    metadata = dict(motion.metadata)
    metadata["joint_map"] = {j: motion.skeleton.joint_names[chosen[j]] for j in BML15.joint_names}
    gaps = None if motion.gaps is None else motion.gaps[:, order]
    return Motion(
        positions=motion.positions[:, order],
        fps=motion.fps,
        skeleton=BML15,
        labels=dict(motion.labels),
        subject=motion.subject,
        source=motion.source,
        gaps=gaps,
        metadata=metadata,
    )
