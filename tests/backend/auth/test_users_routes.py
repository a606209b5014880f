"""The admin's users and tokens API."""

from __future__ import annotations

import pytest
from fastapi.testclient import TestClient

from campata.auth import Role
from campata.auth.testing import bearer, create_user_with_token
from campata.config import Settings


@pytest.fixture
def admin_headers(settings: Settings) -> dict[str, str]:
    _, token = create_user_with_token(settings, "root", Role.ADMIN)
    return bearer(token)


def test_an_admin_creates_lists_reads_updates_and_deletes_users(users_client: TestClient, admin_headers):
    created = users_client.post("/api/users", json={"name": "ada", "role": "inspector"}, headers=admin_headers)
    assert created.status_code == 201
    assert created.json()["name"] == "ada" and created.json()["role"] == "inspector"

    listed = users_client.get("/api/users", headers=admin_headers).json()
    assert listed["count"] == 2
    assert {user["name"] for user in listed["data"]} == {"ada", "root"}

    assert users_client.get("/api/users/ada", headers=admin_headers).json()["role"] == "inspector"
    updated = users_client.patch("/api/users/ada", json={"role": "manager"}, headers=admin_headers)
    assert updated.status_code == 200 and updated.json()["role"] == "manager"

    assert users_client.delete("/api/users/ada", headers=admin_headers).status_code == 204
    assert users_client.get("/api/users/ada", headers=admin_headers).status_code == 404


def test_a_duplicate_or_invalid_user_is_refused(users_client: TestClient, admin_headers):
    assert users_client.post("/api/users", json={"name": "ada", "role": "viewer"}, headers=admin_headers).status_code == 201
    duplicate = users_client.post("/api/users", json={"name": "ada", "role": "viewer"}, headers=admin_headers)
    assert duplicate.status_code == 409 and "already exists" in duplicate.json()["detail"]
    assert users_client.post("/api/users", json={"name": "ada", "role": "owner"}, headers=admin_headers).status_code == 422
    assert users_client.post("/api/users", json={"name": "a b", "role": "viewer"}, headers=admin_headers).status_code == 422


def test_the_last_admin_cannot_demote_themself(users_client: TestClient, admin_headers):
    answer = users_client.patch("/api/users/root", json={"role": "viewer"}, headers=admin_headers)
    assert answer.status_code == 409
    assert "only admin" in answer.json()["detail"]


def test_an_issued_token_is_shown_once_and_works(users_client: TestClient, admin_headers):
    users_client.post("/api/users", json={"name": "ada", "role": "viewer"}, headers=admin_headers)
    issued = users_client.post("/api/users/ada/tokens", json={"label": "tablet", "expires_in_days": 30}, headers=admin_headers)
    assert issued.status_code == 201
    body = issued.json()
    token = body["token"]
    assert body["active"] is True and body["label"] == "tablet" and body["expires_at"] is not None

    me = users_client.get("/api/users/me", headers=bearer(token))
    assert me.status_code == 200 and me.json()["name"] == "ada"

    listed = users_client.get("/api/users/ada/tokens", headers=admin_headers).json()
    assert listed["count"] == 1
    assert token not in str(listed)
    assert listed["data"][0]["prefix"] == body["prefix"] == token[4:16]


def test_a_revoked_token_is_marked_and_refused(users_client: TestClient, admin_headers):
    users_client.post("/api/users", json={"name": "ada", "role": "viewer"}, headers=admin_headers)
    body = users_client.post("/api/users/ada/tokens", json={}, headers=admin_headers).json()
    revoked = users_client.delete(f"/api/users/ada/tokens/{body['prefix']}", headers=admin_headers)
    assert revoked.status_code == 200
    assert revoked.json()["active"] is False and revoked.json()["revoked_at"] is not None
    assert users_client.get("/api/users/me", headers=bearer(body["token"])).status_code == 401


def test_a_token_is_revoked_only_under_its_owner(users_client: TestClient, admin_headers):
    users_client.post("/api/users", json={"name": "ada", "role": "viewer"}, headers=admin_headers)
    body = users_client.post("/api/users/ada/tokens", json={}, headers=admin_headers).json()
    assert users_client.delete(f"/api/users/root/tokens/{body['prefix']}", headers=admin_headers).status_code == 404
    assert users_client.get("/api/users/me", headers=bearer(body["token"])).status_code == 200


def test_a_non_positive_token_lifetime_is_refused(users_client: TestClient, admin_headers):
    answer = users_client.post("/api/users/root/tokens", json={"expires_in_days": 0}, headers=admin_headers)
    assert answer.status_code == 422


@pytest.mark.parametrize("role", [Role.VIEWER, Role.INSPECTOR, Role.MANAGER])
def test_users_below_admin_cannot_manage_users(users_client: TestClient, settings: Settings, role: Role):
    _, token = create_user_with_token(settings, "someone", role)
    headers = bearer(token)
    assert users_client.get("/api/users", headers=headers).status_code == 403
    assert users_client.post("/api/users", json={"name": "x", "role": "admin"}, headers=headers).status_code == 403
    assert users_client.post("/api/users/someone/tokens", json={}, headers=headers).status_code == 403
    assert users_client.get("/api/users/me", headers=headers).status_code == 200


def test_the_users_api_needs_a_token(users_client: TestClient):
    assert users_client.get("/api/users").status_code == 401
    assert users_client.get("/api/users/me").status_code == 401
