"""Headless rendering with matplotlib (Agg): stick-figure animations and pose strips.

MP4 goes through imageio-ffmpeg (which ships its own ffmpeg binary), GIF through Pillow.
Skeleton drawn left side blue, right side red, midline black; ground plane at the lowest
point; fixed camera per clip.
"""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path

import numpy as np

from motionsynth.core.atomic import atomic_path
from motionsynth.core.errors import MotionsynthError
from motionsynth.core.motion import Motion, segment_text
from motionsynth.core.progress import track

ANIMATION_SUFFIXES = (".mp4", ".gif")
STRIP_SUFFIXES = (".png", ".pdf")


def _pyplot():
    try:
        import matplotlib

        matplotlib.use("Agg")
        import matplotlib.pyplot as plt
    except ImportError:
        raise MotionsynthError("rendering needs matplotlib: pip install 'motionsynth[viz]'") from None
    return plt


def _colour(motion: Motion, bone: tuple[int, int]) -> str:
    name = motion.skeleton.joint_names[bone[1]]
    return "tab:blue" if "left" in name else "tab:red" if "right" in name else "black"


def _title(motion: Motion, title: str | None) -> str:
    if title:
        return title
    labels = " ".join(str(v) for _, v in sorted(motion.labels.items()))
    return f"{motion.source or 'motion'}: {labels}".strip(": ")


def _limits(motions: Sequence[Motion]) -> tuple[np.ndarray, np.ndarray]:
    points = np.concatenate([m.positions.reshape(-1, 3) for m in motions])
    low, high = points.min(axis=0), points.max(axis=0)
    centre, half = (low + high) / 2, max((high - low).max() / 2, 0.5)
    return centre - half, centre + half


def ground_grid(motions: Sequence[Motion], low: np.ndarray, high: np.ndarray, lines: int = 5) -> np.ndarray:
    """(2 x lines, 2 ends, 3) segments of a square grid over the view's ground, at the motions'
    lowest point: the view is a cube (``_limits``), whose bottom lies below the feet whenever
    the motions span more ground than height, and a grid there left every figure floating."""
    floor = min(float(m.positions[..., 2].min()) for m in motions)
    steps = np.linspace(0.0, high[0] - low[0], lines)
    along_y = [[(low[0] + g, low[1], floor), (low[0] + g, high[1], floor)] for g in steps]
    along_x = [[(low[0], low[1] + g, floor), (high[0], low[1] + g, floor)] for g in steps]
    return np.asarray(along_y + along_x)


def render_animation(
    motions: Sequence[Motion],
    out: str | Path,
    *,
    fps: float = 30.0,
    titles: Sequence[str] | None = None,
    progress: bool = True,
) -> Path:
    """One clip with the motions side by side (grid), at ``fps``, as ``.mp4`` or ``.gif``."""
    out = Path(out)
    if out.suffix.lower() not in ANIMATION_SUFFIXES:
        raise MotionsynthError(f"animation output must end in {' or '.join(ANIMATION_SUFFIXES)}, got {out.name}")
    if not motions:
        raise MotionsynthError("nothing to render")
    plt = _pyplot()
    from mpl_toolkits.mplot3d.art3d import Line3DCollection

    duration = max(m.duration for m in motions)
    count = max(1, int(duration * fps))
    columns = min(len(motions), 4)
    rows = -(-len(motions) // columns)
    figure = plt.figure(figsize=(3.2 * columns, 3.4 * rows), dpi=80)
    low, high = _limits(motions)
    ground = ground_grid(motions, low, high)
    artists = []
    for i, motion in enumerate(motions):
        ax = figure.add_subplot(rows, columns, i + 1, projection="3d")
        ax.view_init(elev=12, azim=-70)
        ax.set_xlim(low[0], high[0]), ax.set_ylim(low[1], high[1]), ax.set_zlim(low[2], high[2])
        ax.set_box_aspect((1, 1, 1))
        ax.set_axis_off()
        # one collection for the ground grid and one for the bones: an artist per line took most of a frame
        ax.add_collection3d(Line3DCollection(ground, colors="0.85", linewidths=0.6, capstyle="projecting"))
        bones = np.asarray(motion.skeleton.bones)
        lines = Line3DCollection(
            motion.positions[0][bones],
            colors=[_colour(motion, b) for b in motion.skeleton.bones],
            linewidths=2,
            capstyle="projecting",
        )
        ax.add_collection3d(lines)
        ax.set_title(_title(motion, titles[i] if titles else None), fontsize=8)
        clock = ax.text2D(0.02, 0.02, "", transform=ax.transAxes, fontsize=7)
        artists.append((motion, bones, lines, clock))
    frames = []
    for k in track(range(count), "rendering", "frame", progress):
        t = k / fps
        for motion, bones, lines, clock in artists:
            lines.set_segments(motion.positions[min(int(t * motion.fps), motion.num_frames - 1)][bones])
            segment = motion.segment_at(t)
            clock.set_text(
                f"{min(t, motion.duration):.2f} s" + ("" if segment is None else f"  {segment_text(segment)}")
            )
        figure.canvas.draw()
        frames.append(np.asarray(figure.canvas.buffer_rgba())[..., :3].copy())
    plt.close(figure)
    _write_frames(frames, out, fps)
    return out


def _write_frames(frames: list[np.ndarray], out: Path, fps: float) -> None:
    with atomic_path(out) as temporary:
        if out.suffix.lower() == ".gif":
            from PIL import Image

            images = [Image.fromarray(f) for f in frames]
            images[0].save(
                temporary, format="GIF", save_all=True, append_images=images[1:], duration=int(1000 / fps), loop=0
            )
        else:
            try:
                import imageio.v2 as imageio
            except ImportError:
                raise MotionsynthError(
                    "MP4 output needs imageio and imageio-ffmpeg: pip install 'motionsynth[viz]'"
                ) from None
            height, width = frames[0].shape[:2]
            with imageio.get_writer(
                temporary, format="FFMPEG", fps=fps, codec="libx264", macro_block_size=1, ffmpeg_log_level="error"
            ) as writer:
                for frame in frames:
                    writer.append_data(frame[: height - height % 2, : width - width % 2])


def segment_label(motion: Motion, seconds: float) -> str:
    """For a timeline's take, a new line and the segment at ``seconds`` ("" else)."""
    segment = motion.segment_at(seconds)
    return "" if segment is None else "\n" + segment_text(segment)


def pose_strip(
    motions: Sequence[Motion],
    out: str | Path,
    *,
    poses: int = 10,
    titles: Sequence[str] | None = None,
    spacing: float = 0.6,
) -> Path:
    """Side views (X forward, Z up) of poses at regular times, one row per motion (Fig. 5)."""
    out = Path(out)
    if out.suffix.lower() not in STRIP_SUFFIXES:
        raise MotionsynthError(f"pose strip output must end in {' or '.join(STRIP_SUFFIXES)}, got {out.name}")
    if not motions:
        raise MotionsynthError("nothing to render")
    plt = _pyplot()
    from matplotlib.collections import LineCollection

    figure, axes = plt.subplots(len(motions), 1, figsize=(10, 1.9 * len(motions)), squeeze=False)
    for ax, (i, motion) in zip(axes[:, 0], enumerate(motions)):
        p = motion.positions
        bones = np.asarray(motion.skeleton.bones)  # (B, 2)
        colours = [_colour(motion, (a, b)) for a, b in motion.skeleton.bones]
        segments = []  # one collection per row: a line object per bone and pose took seconds to draw
        label_height = p[..., 2].min() - 0.12
        for k, t in enumerate(np.linspace(0, motion.duration - 1 / motion.fps, poses)):
            pose = p[int(t * motion.fps)]
            base = pose[motion.skeleton.index("pelvis"), 0] if "pelvis" in motion.skeleton.joint_names else 0.0
            side = pose[:, [0, 2]] - [base - k * spacing, 0.0]  # (J, 2): X shifted to slot k, Z
            segments.append(side[bones])  # (B, 2 ends, 2)
            ax.text(k * spacing, label_height, f"{t:.1f} s{segment_label(motion, t)}", fontsize=6, ha="center")
        lines = LineCollection(np.concatenate(segments), colors=colours * poses, linewidths=1.5, capstyle="projecting")
        ax.add_collection(lines)
        ax.autoscale_view()
        ax.set_title(_title(motion, titles[i] if titles else None), fontsize=9, loc="left")
        ax.set_aspect("equal")
        ax.axis("off")
    figure.tight_layout()
    with atomic_path(out) as temporary:
        figure.savefig(temporary, dpi=110, format=out.suffix.lower()[1:])
    plt.close(figure)
    return out
