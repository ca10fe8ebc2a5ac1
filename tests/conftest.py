"""Shared fixtures. Real motion-capture files live in ../shared/data/real (never copied here);
tests that need them skip with a reason where that folder is absent."""

from __future__ import annotations

import os
from pathlib import Path

import numpy as np
import pytest

os.environ.setdefault("MOTIONSYNTH_CACHE", str(Path(__file__).resolve().parent / ".cache"))
if os.environ.get("PYTEST_XDIST_WORKER"):  # one thread per worker: two workers share the 2 cores (pyproject.toml)
    os.environ.setdefault("OMP_NUM_THREADS", "1")

REPO = Path(__file__).resolve().parents[1]
REAL = REPO.parent / "shared" / "data" / "real"
REAL_PTD = REAL / "bml" / "ale_walk_nu_1_fin.ptd"
REAL_BVH = sorted((REAL / "bvh_xia").glob("*.bvh")) if (REAL / "bvh_xia").is_dir() else []


@pytest.fixture
def real_ptd() -> Path:
    if not REAL_PTD.is_file():
        pytest.skip(f"real Body Movement Library file not found at {REAL_PTD} (../shared/data/real is absent)")
    return REAL_PTD


@pytest.fixture
def real_bvh() -> list[Path]:
    if not REAL_BVH:
        pytest.skip(f"real BVH files not found under {REAL / 'bvh_xia'} (../shared/data/real is absent)")
    return REAL_BVH


@pytest.fixture
def rng() -> np.random.Generator:
    return np.random.default_rng(0)
