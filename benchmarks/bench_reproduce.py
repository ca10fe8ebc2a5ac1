"""Wall time of ``motionsynth reproduce --preset fast`` (default) on the built-in synthetic
library, per stage, into a fresh folder. Takes most of an hour on 2 CPU cores.

    python benchmarks/bench_reproduce.py [--preset fast] [--out DIR]
"""

from __future__ import annotations

import argparse
import json
import tempfile
import time
from pathlib import Path

from motionsynth.workflows.reproduce import reproduce


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--preset", default="fast")
    parser.add_argument("--out", type=Path, help="output folder (default: a temporary one)")
    args = parser.parse_args()
    out = args.out or Path(tempfile.mkdtemp(prefix="bench-reproduce-"))
    start = time.perf_counter()
    results = reproduce(out, preset=args.preset, progress=False)
    total = time.perf_counter() - start
    print(json.dumps({k: round(v, 1) for k, v in results["timings_s"].items()}, indent=1))
    print(
        f"reproduce --preset {args.preset}: {total / 60:.1f} min wall time (aim for fast: under 60 min); report in {out}"
    )


if __name__ == "__main__":
    main()
