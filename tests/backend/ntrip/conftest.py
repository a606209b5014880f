"""Fixtures for the NTRIP tests: the RTCM 3 frames of a real base-station log and a local caster
serving them (campata.ntrip.testing.LocalCaster)."""

from __future__ import annotations

from collections.abc import Iterator
from pathlib import Path

import pytest

from campata.ntrip.testing import RTCM_LOG, LocalCaster, read_rtcm_frames


@pytest.fixture(scope="session")
def rtcm_frames(shared_data: Path) -> list[bytes]:
    frames = read_rtcm_frames(shared_data / RTCM_LOG)
    assert len(frames) > 100
    return frames


@pytest.fixture
def caster(rtcm_frames: list[bytes]) -> Iterator[LocalCaster]:
    server = LocalCaster(rtcm_frames)
    server.start()
    yield server
    server.stop()
