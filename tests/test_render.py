import numpy as np
import pytest

import motionsynth
from motionsynth import MotionsynthError
from motionsynth.cli.main import main
from motionsynth.viz.render import _limits, ground_grid, pose_strip, render_animation
from tests.helpers import recording


@pytest.fixture
def motions():
    return [
        recording("walk").with_positions(recording("walk").positions[:90]),
        recording("knock").with_positions(recording("knock").positions[:60]),
    ]


def test_gif_and_mp4_animations(tmp_path, motions):
    from PIL import Image

    gif = render_animation(motions, tmp_path / "a.gif", fps=10, progress=False)
    with Image.open(gif) as image:
        assert image.n_frames == 15  # 1.5 s at 10 fps
        first = np.asarray(image.convert("RGB")).copy()
        image.seek(10)
        assert not np.array_equal(first, np.asarray(image.convert("RGB")))  # the figure moves
    imageio = pytest.importorskip("imageio.v2", reason="imageio-ffmpeg (viz extra) writes MP4")
    mp4 = render_animation(motions[:1], tmp_path / "a.mp4", fps=10, progress=False)
    with imageio.get_reader(mp4) as reader:
        assert sum(1 for _ in reader) == 15


@pytest.mark.parametrize("suffix, magic", [(".png", b"\x89PNG"), (".pdf", b"%PDF")])
def test_pose_strips(tmp_path, motions, suffix, magic):
    out = pose_strip(motions, tmp_path / f"strip{suffix}", poses=6)
    assert out.read_bytes()[:4] == magic


def test_render_cli_and_bad_output(tmp_path, motions, capsys):
    motionsynth.save(motions, tmp_path / "m.npz")
    assert main(["render", str(tmp_path / "m.npz"), "--out", str(tmp_path / "s.png")]) == 0
    assert main(["render", str(tmp_path / "m.npz"), "--out", str(tmp_path / "s.avi")]) == 2
    assert "must end in one of .mp4, .gif, .png, .pdf" in capsys.readouterr().err
    assert main(["render", str(tmp_path / "m.npz"), "--out", str(tmp_path / "no" / "s.gif")]) == 2
    with pytest.raises(MotionsynthError, match="nothing to render"):
        pose_strip([], tmp_path / "x.png")
    assert sorted(p.name for p in tmp_path.iterdir()) == ["m.npz", "s.png"]


def test_a_takes_poses_are_labelled_with_their_segment():
    from motionsynth.viz.render import segment_label
    from tests.helpers import recording

    walk = recording("walk", "neutral", 0)
    take = walk.with_positions(walk.positions, metadata={"timeline": [
        {"action": "walk", "affect": None, "start_s": 0.0, "end_s": 2.0},
        {"action": "knock", "affect": "sad", "start_s": 2.0, "end_s": walk.duration}]})  # fmt: skip
    assert [segment_label(take, t) for t in (0.0, 1.99, 2.0, walk.duration)] == [
        "\nwalk",
        "\nwalk",
        "\nknock@sad",
        "\nknock@sad",
    ]
    assert segment_label(walk, 1.0) == ""  # not a take


def test_the_ground_grid_lies_under_the_feet_not_at_the_bottom_of_the_view(motions):
    low, high = _limits(motions)  # a cube: a walk spans more ground than height
    floor = min(float(m.positions[..., 2].min()) for m in motions)
    assert low[2] < floor - 0.1  # the view's bottom is well below the feet
    grid = ground_grid(motions, low, high)
    assert grid.shape == (10, 2, 3) and np.allclose(grid[..., 2], floor)
    assert np.allclose(grid[..., 0].min(), low[0]) and np.allclose(grid[..., 1].max(), high[1])
