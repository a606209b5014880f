"""Fixtures for the simulator tests: sessions simulated once per test run, and the log schema."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from campata.sim import simulate, write_session

REPO_ROOT = Path(__file__).resolve().parents[3]
SCHEMA_PATH = REPO_ROOT / "frontend" / "src" / "session" / "session-log.schema.json"


@pytest.fixture(scope="session")
def schema() -> dict:
    return json.loads(SCHEMA_PATH.read_text())


@pytest.fixture(scope="session")
def session_log(tmp_path_factory):
    """Write (once) and parse the log of a scenario/seed: returns (session, records)."""
    cache: dict = {}

    def get(name: str, seed: int = 1, **kw):
        key = (name, seed, tuple(sorted(kw.items())))
        if key not in cache:
            s = simulate(name, seed, **kw)
            path = tmp_path_factory.mktemp("sim") / f"{name}-{seed}.jsonl"
            write_session(s, path)
            with open(path) as f:
                cache[key] = (s, [json.loads(line) for line in f], path)
        return cache[key]

    return get
