"""Fixtures shared by every backend test."""

from __future__ import annotations

import os
from pathlib import Path

import pytest

REPO_ROOT = Path(__file__).resolve().parents[2]
VECTORS_DIR = REPO_ROOT / "tests" / "vectors"


def shared_data_dir() -> Path:
    """The public sample files (``../shared/data`` beside the checkout, or $CAMPATA_SHARED_DATA)."""
    return Path(os.environ.get("CAMPATA_SHARED_DATA", REPO_ROOT.parent / "shared" / "data"))


@pytest.fixture(scope="session")
def shared_data() -> Path:
    path = shared_data_dir()
    if not path.is_dir():
        pytest.skip(f"shared sample data not found at {path} (set CAMPATA_SHARED_DATA)")
    return path


@pytest.fixture(scope="session")
def vectors_dir() -> Path:
    return VECTORS_DIR
