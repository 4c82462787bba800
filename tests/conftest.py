"""Shared fixtures. Real sensor data is read in place from ../shared/data (or $OBJCAT_DATA)."""

from __future__ import annotations

import os
from pathlib import Path

import pytest

from objcat import runtime

runtime.configure()  # as the CLI does: numba's threading layer and width, before any stage


def _find_shared_data() -> Path:
    """``shared/data`` beside the repository (or beside any folder above it, so that git
    worktrees nested one level deeper find it too)."""
    for folder in Path(__file__).resolve().parents[1].parents:
        if (folder / "shared" / "data").is_dir():
            return folder / "shared" / "data"
    return Path(__file__).resolve().parents[1].parent / "shared" / "data"


DATA_DIR = Path(os.environ.get("OBJCAT_DATA") or _find_shared_data())
MOSD_LEARN = DATA_DIR / "mosd" / "learn"
PCL_DIR = DATA_DIR / "pcl"


@pytest.fixture(scope="session")
def data_dir() -> Path:
    if not DATA_DIR.is_dir():
        pytest.skip(f"shared data not found at {DATA_DIR}")
    return DATA_DIR


@pytest.fixture(scope="session")
def mosd_learn(data_dir: Path) -> Path:
    return MOSD_LEARN
