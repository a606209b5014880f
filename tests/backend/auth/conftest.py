"""Fixtures for the access-control tests: a fresh platform directory and an app serving the users routes."""

from __future__ import annotations

from collections.abc import Iterator
from pathlib import Path

import pytest
from fastapi import FastAPI
from fastapi.testclient import TestClient

from campata.api.routes import users
from campata.auth import AuthStore
from campata.config import Settings


@pytest.fixture
def settings(tmp_path: Path) -> Settings:
    return Settings(data_dir=tmp_path / "data", secret_key="a-test-pepper-that-is-not-the-default")


@pytest.fixture
def auth_store(settings: Settings) -> Iterator[AuthStore]:
    store = AuthStore.open(settings)
    yield store
    store.close()


@pytest.fixture
def users_client(settings: Settings) -> Iterator[TestClient]:
    """The users router alone in an app, with the settings the dependencies read."""
    app = FastAPI()
    app.state.settings = settings
    app.include_router(users.router)
    with TestClient(app) as client:
        yield client
    if hasattr(app.state, "auth_store"):
        app.state.auth_store.close()
