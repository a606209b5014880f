"""Fixtures for the access-control tests: a fresh platform directory, an app serving the users
routes, and a world of two organisations with every kind of caller (:class:`World`)."""

from __future__ import annotations

import shutil
import time
from collections.abc import Iterator
from dataclasses import dataclass
from datetime import timedelta
from pathlib import Path

import pytest
from fastapi import FastAPI
from fastapi.testclient import TestClient

from campata.api.routes import users
from campata.auth import AuthStore, Role
from campata.auth.dependencies import CSRF_HEADER, SESSION_COOKIE
from campata.auth.testing import bearer, create_user_with_token
from campata.config import Settings
from campata.main import create_app

from tests.backend.api.test_sessions import session_log
from tests.backend.images.conftest import demo_template  # noqa: F401 - fixture
from tests.backend.images.test_api import pier_photo
from tests.backend.services.helpers import viaduct_ifc  # noqa: F401 - fixture

MEMBERS = {"viewer": Role.VIEWER, "inspector": Role.INSPECTOR, "manager": Role.MANAGER}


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


@dataclass
class World:
    """The demo viaduct (scene, model, a photo, a session log) in the default organisation and a
    scene "Elsewhere" of organisation ``other``, on the app as ``campata serve`` runs it, with a
    request header per caller (``headers``): "viewer", "inspector", "manager" of the default
    organisation, "other manager", "admin", "no organisation", "no token", "malformed token",
    "expired token", "revoked token", "signed-in manager" (session cookie and CSRF header) and
    "signed-in manager without CSRF"."""

    client: TestClient
    settings: Settings
    headers: dict[str, dict[str, str]]
    ids: dict[str, str]
    ifc: Path
    counter: int = 0

    @property
    def platform(self):
        return self.client.app.state.platform

    def fresh(self, kind: str):
        """A new object of ``kind`` in the default organisation, for a call that removes one."""
        self.counter += 1
        n, inspector = self.counter, self.headers["inspector"]
        auth: AuthStore = self.platform.auth
        if kind == "scene":
            return self.client.post("/api/scenes", json={"name": f"To delete {n}"},
                                    headers=self.headers["manager"]).json()["id"]
        if kind == "model":
            scene = self.fresh("scene")
            with open(self.ifc, "rb") as f:
                answer = self.client.post(f"/api/scenes/{scene}/models", headers=inspector,
                                          files={"file": ("viaduct.ifc", f, "application/octet-stream")})
            assert answer.status_code == 202, answer.text
            return answer.json()["id"]
        if kind == "image":
            data, _ = pier_photo(self.ids, seed=1000 + n)  # it shows pier P01: linked to its elements
            answer = self.client.post("/api/images", headers=inspector, data={"scene_id": self.ids["scene_id"]},
                                      files={"file": ("p.jpg", data, "image/jpeg")})
            assert answer.status_code == 201, answer.text
            return answer.json()["id"]
        if kind == "user":
            return auth.create_user(f"leaving-{n}", Role.VIEWER).name
        if kind == "token":
            return auth.create_token(self.ids["name"]).info.prefix
        if kind == "organisation":
            return auth.create_organisation(f"leaving-{n}", f"Leaving {n}").id
        if kind == "session":
            signed_in = auth.sign_in("cookie-manager", "a long enough passphrase", "testclient", _quiet)
            return f"{SESSION_COOKIE}={signed_in.secret}", signed_in.csrf
        raise KeyError(kind)


class _Quiet:
    def info(self, *args) -> None: ...
    def warning(self, *args) -> None: ...


_quiet = _Quiet()


@pytest.fixture(scope="module")
def world(demo_template, viaduct_ifc, tmp_path_factory) -> Iterator[World]:  # noqa: F811 - fixtures
    template, info = demo_template
    data_dir = tmp_path_factory.mktemp("matrix") / "data"
    shutil.copytree(template, data_dir)
    settings = Settings(_env_file=None, data_dir=data_dir, secret_key="an-images-test-pepper", jobs_isolated=False)
    headers = {role: bearer(create_user_with_token(settings, role, role)[1]) for role in MEMBERS}
    headers["admin"] = bearer(create_user_with_token(settings, "platform-admin", Role.ADMIN)[1])
    store = AuthStore.open(settings)
    try:
        store.create_organisation("other", "Another organisation")
        store.create_user("other-manager", Role.MANAGER, "other")
        headers["other manager"] = bearer(store.create_token("other-manager").token)
        store.create_user("nobody", Role.VIEWER)
        store.remove_membership("nobody", "default")
        headers["no organisation"] = bearer(store.create_token("nobody").token)
        headers["no token"] = {}
        headers["malformed token"] = bearer("cmp_" + "Q" * 12 + "_" + "W" * 43)
        headers["expired token"] = bearer(store.create_token("manager", expires_in=timedelta(milliseconds=50)).token)
        revoked = store.create_token("manager")
        store.revoke_token(revoked.info.prefix)
        headers["revoked token"] = bearer(revoked.token)
        store.create_user("cookie-manager", Role.MANAGER)
        store.set_password("cookie-manager", "a long enough passphrase")
    finally:
        store.close()
    time.sleep(0.1)  # the expired token's 50 ms are over
    with TestClient(create_app(settings)) as client:
        w = World(client, settings, headers, dict(info, name="viewer"), viaduct_ifc)
        session = w.fresh("session")
        headers["signed-in manager"] = {"Cookie": session[0], CSRF_HEADER: session[1]}
        headers["signed-in manager without CSRF"] = {"Cookie": session[0]}
        w.ids["image_id"] = w.fresh("image")
        uploaded = client.post("/api/sessions", content=session_log(info), headers={
            **headers["inspector"], "Content-Type": "application/jsonl"})
        assert uploaded.status_code == 201, uploaded.text
        w.ids["session_id"] = uploaded.json()["id"]
        w.ids["job_id"] = w.platform.index.get_model(info["model_id"]).job_id
        depicts = client.get(f"/api/images/{w.ids['image_id']}", headers=headers["viewer"]).json()["depicts"]
        assert depicts, "the world's photo shows no element"
        w.ids["global_id"] = depicts[0]["global_id"]
        other = client.post("/api/scenes", json={"name": "Elsewhere"}, headers=headers["other manager"])
        assert other.status_code == 201 and other.json()["organisation"] == "other", other.text
        w.ids["other_scene_id"] = other.json()["id"]
        yield w
