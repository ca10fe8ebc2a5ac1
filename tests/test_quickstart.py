import json

import pytest

from motionsynth.cli.main import main
from motionsynth.workflows.quickstart import quickstart


def test_quickstart_end_to_end_with_tiny_networks(tmp_path, capsys):
    """Every stage of the main job (library, prepare, train, generate, check) in seconds."""
    code = main(["quickstart", "--out", str(tmp_path), "--iterations", "2", "--config", "smoke", "--no-pictures"])
    out = capsys.readouterr().out
    assert code in (0, 1) and "SYNTHETIC" in out and "bone_length_error" in out
    report = json.loads((tmp_path / "quickstart.json").read_text())
    assert set(report["checks"]) == {
        "bone_length_error_below_5_percent", "seam_jump_at_most_twice_real_step",
        "temporal_spread_at_least_half_real", "classifier_agrees_80_percent",
    }  # fmt: skip
    assert set(report["per_action"]) == {"knock", "lift", "throw", "walk"}
    from motionsynth import load_many

    samples = load_many(tmp_path / "samples.npz")
    assert {m.labels["action"] for m in samples} == {"knock", "lift", "throw", "walk"}
    assert all(m.num_frames == 125 and m.source == "generated" for m in samples)
    assert (tmp_path / "prepared" / "manifest.json").is_file() and list((tmp_path / "runs").iterdir())


@pytest.mark.slow
def test_quickstart_preset_meets_its_checks(tmp_path):
    """The real main job (about 5 minutes on 2 cores): held-out subjects' seeds must give
    bones within 5 %, a seam no larger than twice the real frame step, living motion, and
    the requested action by the run's classifier in 80 % of futures."""
    report = quickstart(tmp_path, progress=False)
    assert report["all_checks_pass"], report["summary"]
    assert {"viewer", "gif", "pose_strip"} <= set(report["pictures"])
