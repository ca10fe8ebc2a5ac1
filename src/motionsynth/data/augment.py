"""Augmentation: left/right mirroring."""

from __future__ import annotations

import numpy as np

from motionsynth.core.motion import Motion
from motionsynth.data.preprocess import facing


def mirror(motion: Motion) -> Motion:
    """Swap left and right: reflect across the body's sagittal plane at frame 0 and relabel
    joints through the skeleton's mirror map. Mirroring twice gives the motion back."""
    forward = facing(motion)[0]
    left = np.array([-forward[1], forward[0], 0.0])  # horizontal, 90 degrees anticlockwise of forward
    origin = motion.positions[0, motion.skeleton.index("pelvis")].astype(np.float64)
    p = motion.positions.astype(np.float64) - origin
    reflected = p - 2.0 * (p @ left)[..., None] * left + origin
    order = list(motion.skeleton.mirror)
    gaps = None if motion.gaps is None else motion.gaps[:, order]
    return motion.with_positions(
        reflected[:, order],
        gaps=gaps,
        metadata=dict(motion.metadata, mirrored=not motion.metadata.get("mirrored", False)),
    )
