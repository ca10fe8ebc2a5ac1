import json
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from motionsynth.cli.main import main
from motionsynth.core.errors import MotionsynthError
from motionsynth.formats.ptd import format_ptd
from tests.helpers import in_process, recording

SMALL_SPEC = "synthetic:subjects=2,repetitions=1,walks=1,walk_seconds=8"


def run_cli(*args, cwd=None):
    env = dict(os.environ, PYTHONPATH=str(Path(__file__).resolve().parents[1] / "src"))
    return subprocess.run(
        [sys.executable, "-m", "motionsynth", *args], capture_output=True, text=True, cwd=cwd, env=env, timeout=300
    )


def test_info_json_on_the_real_folder(real_ptd):
    result = run_cli("data", "info", str(real_ptd.parent), "--json")
    assert result.returncode == 0, result.stderr
    info = json.loads(result.stdout)
    assert info["motions"] == 1 and info["subjects"] == ["ale"] and info["frames"] == 1500 and info["fps"] == [60.0]
    assert info["label_counts"] == {"action": {"walk": 1}, "affect": {"neutral": 1}}
    assert info["gaps"] == 0 and info["skipped"] == [] and "1501" in info["notes"][0]["note"]


def test_info_says_synthetic(capsys, tmp_path, monkeypatch):
    monkeypatch.setenv("MOTIONSYNTH_CACHE", str(tmp_path))
    assert main(["data", "info", SMALL_SPEC]) == 0
    out = capsys.readouterr().out
    assert "SYNTHETIC" in out and "2 subjects" in out


def test_synth_then_prepare_then_info(tmp_path, capsys):
    assert (
        main(["data", "synth", "--out", str(tmp_path / "lib"), "--subjects", "3", "--repetitions", "1", "--walks", "1"])
        == 0
    )
    assert main(["data", "info", str(tmp_path / "lib"), "--json"]) == 0
    info = json.loads(capsys.readouterr().out.split("\n", 1)[1])
    assert info["motions"] == 3 * 4 * 4 and info["sources"] == ["synthetic"]
    assert (
        main(
            [
                "data",
                "prepare",
                str(tmp_path / "lib"),
                "--out",
                str(tmp_path / "prep"),
                "--test-fraction",
                "0.34",
                "--actions",
                "walk,knock",
            ]
        )
        == 0
    )
    manifest = json.loads((tmp_path / "prep" / "manifest.json").read_text())
    assert manifest["data_source"] == "synthetic" and len(manifest["test_subjects"]) == 1
    assert set(manifest["counts"]["train"]["action"]) == {"walk", "knock"}


@pytest.mark.parametrize(
    "args, message",
    [
        (["data", "info", "/no/such/folder"], "/no/such/folder does not exist"),
        (["data", "info", "{empty}"], "holds no motion files"),
        (["data", "info", "{bad}"], "line 3: expected 45 numbers (15 joints x 3), found 44"),
        (["data", "prepare", "synthetic:subject=2", "--out", "{out}"], "valid keys: subjects"),
        (["data", "prepare", "{lib}", "--out", "{out}", "--actions", "jump"], "unknown action 'jump'"),
        (["data", "prepare", "{lib}", "--out", "{lib}"], "already exists"),
        (["data", "prepare", "{short}", "--out", "{out}"], "no windows could be cut"),
    ],
)
def test_bad_input_is_one_line_and_exit_2(tmp_path, args, message):
    (tmp_path / "empty").mkdir()
    bad = tmp_path / "bad.ptd"
    bad.write_bytes(b"2\n" + b"1 " * 45 + b"\n" + b"1 " * 44 + b"\n")
    lib = tmp_path / "lib"
    lib.mkdir()
    walk = recording()
    (lib / f"{walk.subject}_walk_nu_1_fin.ptd").write_bytes(format_ptd(walk))
    short = tmp_path / "short.npz"
    from motionsynth import save

    save(walk.with_positions(walk.positions[:50], gaps=None), short)
    names = {"empty": tmp_path / "empty", "bad": bad, "lib": lib, "out": tmp_path / "out", "short": short}
    result = run_cli(*[a.format(**names) for a in args])
    assert result.returncode == 2
    lines = result.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("motionsynth: error: ") and message in lines[0], result.stderr
    assert "Traceback" not in result.stderr
    assert not (tmp_path / "out").exists()


def test_help_everywhere():
    for args in (
        ["--help"],
        ["data", "--help"],
        ["data", "info", "--help"],
        ["data", "prepare", "--help"],
        ["data", "synth", "--help"],
        ["data", "calibrate", "--help"],
    ):
        result = run_cli(*args)
        assert result.returncode == 0 and "usage: motionsynth" in result.stdout


def test_calibrate_recognition_command():
    """LOSO recognition on a tiny easy library: the JSON layout of docs/synthetic.md, and a macro F1
    far above chance (25 %) with two training subjects (one of the three held-out subjects is
    mostly called "knock": two subjects are too few to generalise from, so no tighter bound)."""
    spec = "synthetic:subjects=3,repetitions=1,walks=1,difficulty=easy"
    result = run_cli("data", "calibrate", "--recognition", spec, "--json", "--steps", "300")
    assert result.returncode == 0, result.stdout + result.stderr
    out = json.loads(result.stdout)
    assert out["classifier"]["steps"] == 300
    assert set(out["loso"]) == set(out["loso_std"]) == {"1.0", "0.2", "0.1"}
    assert set(out["loso"]["1.0"]) == {"knock", "lift", "throw", "walk"} and out["subjects"] == 3
    assert out["macro_f1"]["1.0"] > 50 and out["windows"] > 200
    assert 0 <= out["affect_accuracy"] <= 100 and out["paper_real_loso"]["lift"] == 83
    assert "[2/3]" in result.stderr  # progress goes to stderr, the JSON alone to stdout
    bad = in_process("data", "calibrate", "--recognition", "synthetic:subjects=3", "synthetic:subjects=4")
    assert bad.returncode != 0 and "takes one library" in bad.stderr and "Traceback" not in bad.stderr
    bad = in_process("data", "calibrate", "--recognition", spec, "--steps", "0")
    assert bad.returncode != 0 and "--steps must be at least 1" in bad.stderr and "Traceback" not in bad.stderr


def test_calibrate_command(real_ptd):
    result = run_cli("data", "calibrate", str(real_ptd), "--subjects", "30", "--json")
    assert result.returncode == 0, result.stdout + result.stderr
    rows = json.loads(result.stdout)
    assert all(r["contained"] for r in rows) and np.isclose(
        next(r for r in rows if r["measure"] == "thigh (m)")["real"][0], 0.454, atol=0.005
    )


def test_full_disk_is_one_line_naming_the_file_and_leaves_nothing_behind(tmp_path):
    """A real write failure: the kernel refuses to let the process write files over 200 kB
    (RLIMIT_FSIZE; Python ignores SIGXFSZ, so the write fails with EFBIG as on a full disk)."""
    import resource

    def limit() -> None:
        resource.setrlimit(resource.RLIMIT_FSIZE, (200_000, 200_000))

    env = dict(
        os.environ,
        PYTHONPATH=str(Path(__file__).resolve().parents[1] / "src"),
        MOTIONSYNTH_CACHE=str(tmp_path / "cache"),
    )
    out = tmp_path / "prepared"
    result = subprocess.run(
        [sys.executable, "-m", "motionsynth", "data", "prepare", SMALL_SPEC, "--out", str(out)],
        capture_output=True, text=True, env=env, timeout=300, preexec_fn=limit,
    )  # fmt: skip
    assert result.returncode == 2, result.stderr
    lines = result.stderr.strip().splitlines()
    assert lines[-1].startswith("motionsynth: error: could not write ") and "File too large" in lines[-1], lines
    assert "MB free on that disk" in lines[-1] and "Traceback" not in result.stderr
    assert not out.exists() and not [p for p in tmp_path.rglob("*") if ".tmp" in p.name]


def test_debug_shows_the_traceback_and_unexpected_errors_get_a_hint(capsys):
    from motionsynth.cli.main import _report

    assert main(["data", "info", "/no/such/folder"]) == 2
    with pytest.raises(MotionsynthError):
        main(["data", "info", "/no/such/folder", "--debug"])
    assert _report(RuntimeError("boom")) == 1
    err = capsys.readouterr().err
    assert "motionsynth: unexpected error: RuntimeError: boom (rerun with --debug" in err
