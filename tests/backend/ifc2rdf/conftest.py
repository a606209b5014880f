"""Paths of the sample IFC files the IFC tests read in place."""

from __future__ import annotations

from pathlib import Path

import pytest


@pytest.fixture(scope="session")
def ifc_dir(shared_data: Path) -> Path:
    return shared_data / "ifc"
