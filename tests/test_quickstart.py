import json

import pytest

from motionsynth.cli.main import main
from motionsynth.workflows.quickstart import quickstart


def test_quickstart_end_to_end_with_tiny_networks(tmp_path, capsys):
    """Every stage of the main job (library, prepare, train, generate, check) in seconds."""
    code = main(["quickstart", "--out", str(tmp_path), "--iterations", "2", "--config", "smoke", "--no-pictures"])
    captured = capsys.readouterr()
    out = captured.out
    assert code in (0, 1) and "SYNTHETIC" in out and "bone_length_error" in out
    # a line for each stage after training, on stderr (stdout is the report)
    assert "checking samples and 30 s rollouts of every action" in captured.err
    assert "measuring the timeline walk:5,knock:5,lift:5,throw:5" in captured.err
    report = json.loads((tmp_path / "quickstart.json").read_text())
    assert set(report["checks"]) == {
        "bone_length_error_below_5_percent", "seam_jump_at_most_twice_real_step",
        "temporal_spread_at_least_half_real", "real_data_recogniser_agrees_80_percent",
        "rollout_30s_bones_within_half_percent", "rollout_30s_acceleration_within_0.67_1.5x_real",
        "rollout_30s_energy_within_0.67_1.5x_real", "rollout_30s_alive",
    }  # fmt: skip
    assert set(report["per_action"]) == set(report["rollouts_30s"]) == {"knock", "lift", "throw", "walk"}
    assert report["recogniser"]["trained_on"] == "real training split only"
    # an untrained paper-algorithm model: its free positions drift, and the checks must say so
    assert not report["checks"]["rollout_30s_bones_within_half_percent"]
    assert all(r["frames"] >= 29 * r["fps"] for r in report["rollouts_30s"].values())
    from motionsynth import load_many

    samples = load_many(tmp_path / "samples.npz")
    assert {m.labels["action"] for m in samples} == {"knock", "lift", "throw", "walk"}
    assert all(m.num_frames == 125 and m.source == "generated" for m in samples)
    assert (tmp_path / "prepared" / "manifest.json").is_file() and list((tmp_path / "runs").iterdir())
    timeline = report["timeline"]  # measured as benchmarks/bench_timeline.py measures it
    assert [s["action"] for s in timeline["segments"]] == ["walk", "knock", "lift", "throw"]
    assert len(timeline["boundaries"]) == 3 and timeline["takes"] == 16 and "timeline walk:5,knock:5" in out
    from PIL import Image

    from motionsynth.data.prepare import load_prepared
    from motionsynth.generation import Synthesizer
    from motionsynth.workflows.quickstart import draw_timeline

    run = next((tmp_path / "runs").iterdir())
    drawn = draw_timeline(Synthesizer.from_run(run), load_prepared(tmp_path / "prepared"), tmp_path, progress=False)
    with Image.open(drawn["timeline_gif"]) as gif:
        assert gif.n_frames == 150  # 15 s at 10 frames a second
    assert Image.open(drawn["timeline_strip"]).size[0] > 500


@pytest.mark.slow
@pytest.mark.timeout(1800)  # the suite's 300 s is for the default tests
def test_quickstart_preset_meets_its_checks(tmp_path):
    """The real main job (about 7 minutes on 2 cores; its training is time-budgeted, so run it
    alone: ``python -m pytest -m slow -n 0``): every check of the quickstart, against
    held-out real data (docs/improved-model.md; all 8 pass since walking's 3-frame smoothing)."""
    report = quickstart(tmp_path, progress=False)
    assert report["all_checks_pass"], report["summary"]
    assert {"viewer", "gif", "pose_strip", "timeline_gif", "timeline_strip"} <= set(report["pictures"])
