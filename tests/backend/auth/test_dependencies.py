"""The role aliases on a route: 401 without a valid token (RFC 6750 §3), 403 below the role."""

from __future__ import annotations

from collections.abc import Iterator
from datetime import UTC, datetime, timedelta

import pytest
from fastapi import FastAPI
from fastapi.testclient import TestClient

from campata.auth import AuthStore, Role
from campata.auth.dependencies import AdminUser, InspectorUser, ManagerUser, ViewerUser, ensure_first_admin
from campata.auth.testing import bearer, create_user_with_token
from campata.config import Settings

REQUIRED = {"/viewer": Role.VIEWER, "/inspector": Role.INSPECTOR, "/manager": Role.MANAGER, "/admin": Role.ADMIN}


@pytest.fixture
def client(settings: Settings) -> Iterator[TestClient]:
    app = FastAPI()
    app.state.settings = settings

    @app.get("/viewer")
    def viewer(user: ViewerUser) -> dict:
        return {"name": user.name}

    @app.get("/inspector")
    def inspector(user: InspectorUser) -> dict:
        return {"name": user.name}

    @app.get("/manager")
    def manager(user: ManagerUser) -> dict:
        return {"name": user.name}

    @app.get("/admin")
    def admin(user: AdminUser) -> dict:
        return {"name": user.name}

    with TestClient(app) as test_client:
        yield test_client
    app.state.auth_store.close()


@pytest.mark.parametrize("role", list(Role))
def test_each_role_reaches_exactly_the_routes_at_or_below_it(client: TestClient, settings: Settings, role: Role):
    _, token = create_user_with_token(settings, f"user-{role.value}", role)
    for path, required in REQUIRED.items():
        answer = client.get(path, headers=bearer(token))
        if role.allows(required):
            assert answer.status_code == 200, path
            assert answer.json() == {"name": f"user-{role.value}"}
        else:
            assert answer.status_code == 403, path
            assert required.value in answer.json()["detail"]
            assert 'error="insufficient_scope"' in answer.headers["www-authenticate"]


def test_a_request_without_a_token_gets_401_with_a_bearer_challenge(client: TestClient):
    answer = client.get("/viewer")
    assert answer.status_code == 401
    # RFC 6750 §3.1: no error code when the request carries no authentication at all.
    assert answer.headers["www-authenticate"] == 'Bearer realm="campata"'
    assert "Bearer" in answer.json()["detail"]


def test_a_request_with_another_scheme_gets_401(client: TestClient, settings: Settings):
    _, token = create_user_with_token(settings, "ada", Role.ADMIN)
    answer = client.get("/viewer", headers={"Authorization": f"Basic {token}"})
    assert answer.status_code == 401
    assert "error=" in answer.headers["www-authenticate"]


def test_a_wrong_token_gets_401_invalid_token(client: TestClient, settings: Settings):
    _, token = create_user_with_token(settings, "ada", Role.ADMIN)
    for presented in ["cmp_" + "x" * 12 + "_" + "y" * 43, token[:-2] + "zz", "garbage"]:
        answer = client.get("/viewer", headers=bearer(presented))
        assert answer.status_code == 401
        assert 'error="invalid_token"' in answer.headers["www-authenticate"]


def test_an_expired_token_gets_401(client: TestClient, settings: Settings):
    create_user_with_token(settings, "ada", Role.ADMIN)
    two_days_ago = datetime.now(UTC) - timedelta(days=2)
    past = AuthStore(settings.index_path, settings.secret_key, clock=lambda: two_days_ago)
    token = past.create_token("ada", expires_in=timedelta(days=1)).token
    past.close()
    answer = client.get("/viewer", headers=bearer(token))
    assert answer.status_code == 401
    assert answer.json()["detail"] == "the bearer token has expired"


def test_a_revoked_token_gets_401(client: TestClient, settings: Settings):
    _, token = create_user_with_token(settings, "ada", Role.ADMIN)
    assert client.get("/admin", headers=bearer(token)).status_code == 200
    store = AuthStore.open(settings)
    store.revoke_token(token[4:16])
    store.close()
    answer = client.get("/admin", headers=bearer(token))
    assert answer.status_code == 401
    assert answer.json()["detail"] == "the bearer token has been revoked"


def test_the_first_admin_token_is_issued_once(settings: Settings, client: TestClient):
    token = ensure_first_admin(settings)
    assert token is not None
    assert client.get("/admin", headers=bearer(token)).json() == {"name": "admin"}
    assert ensure_first_admin(settings) is None


def test_no_first_admin_is_made_when_users_exist(settings: Settings):
    create_user_with_token(settings, "ada", Role.VIEWER)
    assert ensure_first_admin(settings) is None


def test_services_starting_together_create_one_first_admin(settings: Settings):
    """Several processes call ensure_first_admin at once (the containers of a deployment): one
    admin and one token come out."""
    import subprocess
    import sys

    script = (
        "import sys\n"
        "from campata.config import Settings\n"
        "from campata.auth.dependencies import ensure_first_admin\n"
        "settings = Settings(_env_file=None, data_dir=sys.argv[1], secret_key=sys.argv[2])\n"
        "print(ensure_first_admin(settings) or '')\n"
    )
    settings.data_dir.mkdir(parents=True, exist_ok=True)
    processes = [
        subprocess.Popen(
            [sys.executable, "-c", script, str(settings.data_dir), settings.secret_key],
            stdout=subprocess.PIPE,
            text=True,
        )
        for _ in range(4)
    ]
    outputs = [process.communicate(timeout=120)[0].strip() for process in processes]
    assert all(process.returncode == 0 for process in processes)
    tokens = [output for output in outputs if output]
    assert len(tokens) == 1
    store = AuthStore.open(settings)
    try:
        assert [(user.name, user.role) for user in store.list_users()] == [("admin", Role.ADMIN)]
        assert store.authenticate(tokens[0]).name == "admin"
        assert len(store.list_tokens()) == 1
    finally:
        store.close()
