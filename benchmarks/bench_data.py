"""Data-pipeline speed: PTD parsing against numpy.loadtxt, BVH parsing + forward kinematics,
building the synthetic library, and preparing it. Not part of the test suite.

    python benchmarks/bench_data.py [--real ../shared/data/real]

Prints one table; every figure comes from this run on this machine.
"""

from __future__ import annotations

import argparse
import tempfile
import time
import warnings
from pathlib import Path

import numpy as np

from motionsynth.data.prepare import PrepareOptions, prepare
from motionsynth.data.synthetic import SyntheticSpec, load_synthetic, write_synthetic_tree
from motionsynth.data.synthetic.library import make_recording, recordings
from motionsynth.formats.bvh import forward_kinematics, parse_bvh
from motionsynth.formats.ptd import format_ptd, parse_ptd


def best_of(function, repeats: int = 5) -> float:
    times = []
    for _ in range(repeats):
        start = time.perf_counter()
        function()
        times.append(time.perf_counter() - start)
    return min(times)


def ptd_rows(path: Path) -> list[tuple[str, str]]:
    data = path.read_bytes()
    megabytes = len(data) / 1e6
    frames = int(data.split(b"\n", 1)[0])
    ours = best_of(lambda: parse_ptd(data, path))
    reference = best_of(lambda: np.loadtxt(path, skiprows=1, max_rows=frames))
    return [
        (f"PTD parse, motionsynth ({path.name}, {megabytes:.2f} MB)", f"{megabytes / ours:.0f} MB/s"),
        ("PTD parse, numpy.loadtxt (same file)", f"{megabytes / reference:.0f} MB/s"),
        ("PTD parse speed-up over numpy.loadtxt", f"{reference / ours:.2f}x"),
    ]


def bvh_rows(paths: list[Path]) -> list[tuple[str, str]]:
    texts = [p.read_text() for p in paths]
    frames = sum(parse_bvh(t).values.shape[0] for t in texts)
    seconds = best_of(lambda: [forward_kinematics(parse_bvh(t)) for t in texts])
    return [
        (f"BVH parse + forward kinematics ({len(paths)} files, {frames} frames)", f"{frames / seconds:,.0f} frames/s")
    ]


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--real", type=Path, default=Path(__file__).resolve().parents[2] / "shared" / "data" / "real")
    args = parser.parse_args()
    warnings.simplefilter("ignore")
    rows: list[tuple[str, str]] = []
    real_ptd = args.real / "bml" / "ale_walk_nu_1_fin.ptd"
    if real_ptd.is_file():
        rows += ptd_rows(real_ptd)
    spec = SyntheticSpec()
    with tempfile.TemporaryDirectory() as folder:
        synthetic_ptd = Path(folder) / "walk.ptd"
        synthetic_ptd.write_bytes(format_ptd(make_recording(spec, *next(recordings(spec)))))
        rows += ptd_rows(synthetic_ptd)
        start = time.perf_counter()
        count = write_synthetic_tree(spec, Path(folder) / "lib", progress=False)
        rows.append((f"synthetic library as a PTD tree ({count} files)", f"{time.perf_counter() - start:.1f} s"))
    bvh = sorted((args.real / "bvh_xia").glob("*.bvh"))
    if bvh:
        rows += bvh_rows(bvh)
    start = time.perf_counter()
    motions = load_synthetic(spec, cache=False, progress=False)
    rows.append(
        (
            f"synthetic library in memory ({len(motions)} recordings, default spec)",
            f"{time.perf_counter() - start:.1f} s",
        )
    )
    start = time.perf_counter()
    data = prepare(motions, PrepareOptions(test_fraction=0.2), progress=False)
    rows.append(
        (f"prepare the synthetic library ({len(data.windows)} windows)", f"{time.perf_counter() - start:.1f} s")
    )
    width = max(len(name) for name, _ in rows)
    print(f"{'measure':{width}s}  value")
    for name, value in rows:
        print(f"{name:{width}s}  {value}")


if __name__ == "__main__":
    main()
