"""Sign-in for people: a password gives a session cookie (HttpOnly, Secure, SameSite=Strict) whose
writes need the CSRF token; failures are the same for a wrong name and a wrong password, limited
and logged without the password; a password change or an admin's reset ends the sessions; sessions
end at their lifetime and when idle."""

from __future__ import annotations

import logging
from collections.abc import Iterator
from datetime import UTC, datetime, timedelta
from pathlib import Path

import pytest
from fastapi.testclient import TestClient

from campata.auth import AuthStore, InvalidSessionError, Role, SignInLimitedError, SignInRefusedError
from campata.auth.dependencies import CSRF_HEADER, SESSION_COOKIE
from campata.auth.store import SessionPolicy
from campata.auth.testing import bearer, create_user_with_token
from campata.config import Settings
from campata.main import create_app

PASSWORD = "correct horse battery staple"


@pytest.fixture
def app_client(settings: Settings) -> Iterator[tuple[TestClient, dict[str, str]]]:
    """The whole app over https (the cookie is Secure), with a manager "mara" who has a password."""
    _, admin = create_user_with_token(settings, "root", Role.ADMIN)
    store = AuthStore.open(settings)
    store.create_user("mara", Role.MANAGER)
    store.set_password("mara", PASSWORD)
    store.close()
    with TestClient(create_app(settings), base_url="https://testserver") as client:
        yield client, bearer(admin)


def sign_in(client: TestClient, name: str = "mara", password: str = PASSWORD):
    return client.post("/api/auth/session", json={"name": name, "password": password})


def test_a_password_gives_a_session_cookie_that_only_the_server_reads(app_client):
    client, _ = app_client
    answer = sign_in(client)
    assert answer.status_code == 200, answer.text
    assert answer.json()["user"]["name"] == "mara" and answer.headers["cache-control"] == "no-store"
    cookies = {c.split("=", 1)[0]: c for c in answer.headers.get_list("set-cookie")}
    session = cookies[SESSION_COOKIE].lower()
    assert "httponly" in session and "secure" in session and "samesite=strict" in session and "path=/" in session
    csrf = cookies["campata_csrf"].lower()
    assert "secure" in csrf and "samesite=strict" in csrf and "httponly" not in csrf
    assert client.cookies["campata_csrf"] == answer.json()["csrf_token"]
    me = client.get("/api/users/me")
    assert me.status_code == 200 and me.json()["name"] == "mara"
    assert me.json()["memberships"] == [{"organisation": "default", "role": "manager"}]


def test_writes_with_the_cookie_need_the_csrf_token(app_client):
    client, _ = app_client
    csrf = sign_in(client).json()["csrf_token"]
    refused = client.post("/api/scenes", json={"name": "Ponte Rosso"})
    assert refused.status_code == 403
    assert client.post("/api/scenes", json={"name": "Ponte Rosso"}, headers={CSRF_HEADER: "x" * 43}).status_code == 403
    created = client.post("/api/scenes", json={"name": "Ponte Rosso"}, headers={CSRF_HEADER: csrf})
    assert created.status_code == 201, created.text
    other = TestClient(client.app, base_url="https://testserver")
    other_csrf = sign_in(other).json()["csrf_token"]
    assert other_csrf != csrf
    mixed = client.post("/api/scenes", json={"name": "Ponte Blu"}, headers={CSRF_HEADER: other_csrf})
    assert mixed.status_code == 403  # the token of another session does not do


def test_a_wrong_name_and_a_wrong_password_are_answered_alike_and_logged_without_the_password(app_client, caplog):
    client, _ = app_client
    caplog.set_level(logging.INFO, logger="campata.auth")
    wrong_password = sign_in(client, password="a guess that is wrong 1")
    unknown_name = sign_in(client, name="nobody-here", password="a guess that is wrong 2")
    assert wrong_password.status_code == unknown_name.status_code == 401
    assert wrong_password.json() == unknown_name.json()
    assert SESSION_COOKIE not in wrong_password.headers.get("set-cookie", "")
    failures = [r.getMessage() for r in caplog.records if "sign-in failed" in r.getMessage()]
    assert len(failures) == 2 and "'mara'" in failures[0] and "'nobody-here'" in failures[1]
    logged = "\n".join(r.getMessage() for r in caplog.records)
    assert "a guess that is wrong" not in logged and PASSWORD not in logged


def test_a_name_with_control_characters_is_logged_escaped(app_client, caplog):
    client, _ = app_client
    caplog.set_level(logging.INFO, logger="campata.auth")
    sign_in(client, name="mara\r\nuser root signed in from 10.0.0.1", password="a guess that is wrong")
    assert all("\r" not in r.getMessage() and "\n" not in r.getMessage() for r in caplog.records)


def test_repeated_failures_for_a_name_are_refused_for_a_while_even_with_the_right_password(app_client, caplog):
    client, _ = app_client
    caplog.set_level(logging.INFO, logger="campata.auth")
    limit = SessionPolicy().failures_per_user
    for i in range(limit):
        assert sign_in(client, password=f"guess number {i:04d}").status_code == 401
    limited = sign_in(client)
    assert limited.status_code == 429 and int(limited.headers["retry-after"]) > 0
    assert any("rate limit" in r.getMessage() for r in caplog.records)
    store: AuthStore = client.app.state.platform.auth
    store.create_user("nina", Role.VIEWER)
    store.set_password("nina", PASSWORD)
    assert sign_in(client, name="nina").status_code == 200  # another name from the same address


def test_repeated_failures_from_one_address_are_refused_whatever_the_names(tmp_path: Path):
    store = AuthStore(tmp_path / "index.sqlite3", "pepper", policy=SessionPolicy(failures_per_client=3))
    try:
        store.create_user("ada", Role.VIEWER)
        store.set_password("ada", PASSWORD)
        log = logging.getLogger("campata.auth")
        for i in range(3):
            with pytest.raises(SignInRefusedError):
                store.sign_in(f"guess-{i}", "not the password at all", "192.0.2.7", log)
        with pytest.raises(SignInLimitedError):
            store.sign_in("ada", PASSWORD, "192.0.2.7", log)
        assert store.sign_in("ada", PASSWORD, "192.0.2.8", log).user.name == "ada"
    finally:
        store.close()


def test_changing_ones_password_ends_every_session_and_the_old_password(app_client):
    client, _ = app_client
    csrf = sign_in(client).json()["csrf_token"]
    elsewhere = TestClient(client.app, base_url="https://testserver")
    sign_in(elsewhere)
    wrong = client.post("/api/auth/password", headers={CSRF_HEADER: csrf},
                        json={"current_password": "not my password at all", "new_password": "a brand new passphrase"})
    assert wrong.status_code == 403
    weak = client.post("/api/auth/password", headers={CSRF_HEADER: csrf},
                       json={"current_password": PASSWORD, "new_password": "short"})
    assert weak.status_code == 422
    changed = client.post("/api/auth/password", headers={CSRF_HEADER: csrf},
                          json={"current_password": PASSWORD, "new_password": "a brand new passphrase"})
    assert changed.status_code == 204
    assert client.get("/api/users/me").status_code == 401
    assert elsewhere.get("/api/users/me").status_code == 401
    assert sign_in(client).status_code == 401
    assert sign_in(client, password="a brand new passphrase").status_code == 200


def test_an_admin_resets_a_password_and_signs_the_user_out(app_client):
    client, admin = app_client
    sign_in(client)
    weak = client.put("/api/users/mara/password", json={"password": "mara"}, headers=admin)
    assert weak.status_code == 422
    reset = client.put("/api/users/mara/password", json={"password": "set by the admin today"}, headers=admin)
    assert reset.status_code == 204
    assert client.get("/api/users/me").status_code == 401
    assert sign_in(client, password="set by the admin today").status_code == 200
    listed = client.get("/api/users/mara", headers=admin).json()
    assert listed["has_password"] is True and "password" not in {k for k in listed if k != "has_password"}


def test_signing_out_ends_the_session_on_the_server(app_client):
    client, _ = app_client
    csrf = sign_in(client).json()["csrf_token"]
    cookie = client.cookies[SESSION_COOKIE]
    assert client.delete("/api/auth/session", headers={CSRF_HEADER: csrf}).status_code == 204
    replayed = TestClient(client.app, base_url="https://testserver")
    assert replayed.get("/api/users/me", headers={"Cookie": f"{SESSION_COOKIE}={cookie}"}).status_code == 401


def test_api_tokens_keep_working_beside_the_cookie_and_need_no_csrf(app_client):
    client, admin = app_client
    assert client.post("/api/scenes", json={"name": "By a program"}, headers=admin).status_code == 201


class Clock:
    def __init__(self) -> None:
        self.now = datetime(2026, 12, 20, 8, 0, tzinfo=UTC)

    def __call__(self) -> datetime:
        return self.now


def test_a_session_ends_after_its_lifetime_and_after_a_time_without_use(tmp_path: Path):
    clock = Clock()
    policy = SessionPolicy(lifetime=timedelta(hours=12), idle=timedelta(hours=2))
    store = AuthStore(tmp_path / "index.sqlite3", "pepper", clock=clock, policy=policy)
    log = logging.getLogger("campata.auth")
    try:
        store.create_user("ada", Role.VIEWER)
        store.set_password("ada", PASSWORD)
        busy = store.sign_in("ada", PASSWORD, "192.0.2.1", log)
        idle = store.sign_in("ada", PASSWORD, "192.0.2.1", log)
        for _ in range(11):  # busy is used every hour; idle is not
            clock.now += timedelta(hours=1)
            assert store.authenticate_session(busy.secret)[0].name == "ada"
        with pytest.raises(InvalidSessionError) as idled:
            store.authenticate_session(idle.secret)
        assert idled.value.reason == "idle"
        clock.now += timedelta(hours=1)
        with pytest.raises(InvalidSessionError) as expired:
            store.authenticate_session(busy.secret)
        assert expired.value.reason == "expired"
    finally:
        store.close()


def test_passwords_and_sessions_are_stored_as_hashes_only(settings: Settings):
    store = AuthStore.open(settings)
    store.create_user("ada", Role.VIEWER)
    store.set_password("ada", PASSWORD)
    session = store.sign_in("ada", PASSWORD, "192.0.2.1", logging.getLogger("campata.auth"))
    (hashed,) = store._read("SELECT password_hash FROM auth_users WHERE name = 'ada'")[0]
    store.close()
    assert hashed.startswith("$argon2id$")
    raw = b"".join(p.read_bytes() for p in settings.index_path.parent.glob(settings.index_path.name + "*"))
    for secret in (PASSWORD, session.secret, session.csrf):
        assert secret.encode() not in raw


# ---- the corrections WebSocket with the session cookie ---------------------------------------------

from tests.backend.ntrip.conftest import caster, rtcm_frames  # noqa: E402,F401 - fixtures


def _relay(settings: Settings, caster, headers: dict[str, str]) -> dict:  # noqa: F811 - the fixture's value
    import json

    from fastapi import FastAPI

    from campata.api.routes import ntrip

    app = FastAPI()
    app.state.settings = settings.model_copy(update={"ntrip_casters": caster.address})
    app.include_router(ntrip.router)
    with TestClient(app) as client, client.websocket_connect(
            "/api/ntrip/stream", subprotocols=[ntrip.SUBPROTOCOL], headers=headers) as ws:
        ws.send_text(json.dumps({"caster": caster.address, "mountpoint": caster.mountpoint,
                                 "username": caster.username, "password": caster.password}))
        answer = json.loads(ws.receive_text())
    app.state.auth_store.close()
    return answer


def test_the_corrections_websocket_takes_the_session_cookie_from_this_origin_only(settings: Settings, caster):  # noqa: F811
    store = AuthStore.open(settings)
    store.create_user("ines", Role.INSPECTOR)
    store.set_password("ines", PASSWORD)
    session = store.sign_in("ines", PASSWORD, "192.0.2.1", logging.getLogger("campata.auth"))
    store.close()
    cookie = {"Cookie": f"{SESSION_COOKIE}={session.secret}"}
    assert _relay(settings, caster, {**cookie, "Origin": "http://testserver"})["state"] == "streaming"
    assert _relay(settings, caster, {**cookie, "Origin": "https://evil.example"})["code"] == "unauthorized"
    assert _relay(settings, caster, cookie)["code"] == "unauthorized"  # no Origin: not a page of this site
    assert len(caster.requests) == 1


def test_another_sites_page_cannot_sign_the_browser_in(app_client):
    client, _ = app_client
    forged = client.post("/api/auth/session", json={"name": "mara", "password": PASSWORD},
                         headers={"Origin": "https://evil.example"})
    assert forged.status_code == 403 and SESSION_COOKIE not in forged.headers.get("set-cookie", "")
    own = client.post("/api/auth/session", json={"name": "mara", "password": PASSWORD},
                      headers={"Origin": "https://testserver"})
    assert own.status_code == 200


def test_guessing_the_current_password_to_change_it_meets_the_sign_in_limit(app_client):
    client, _ = app_client
    csrf = sign_in(client).json()["csrf_token"]
    headers = {CSRF_HEADER: csrf}
    for i in range(SessionPolicy().failures_per_user):
        guess = client.post("/api/auth/password", headers=headers,
                            json={"current_password": f"guess number {i:04d}", "new_password": "a brand new passphrase"})
        assert guess.status_code == 403
    limited = client.post("/api/auth/password", headers=headers,
                          json={"current_password": PASSWORD, "new_password": "a brand new passphrase"})
    assert limited.status_code == 429 and int(limited.headers["retry-after"]) > 0
    assert client.get("/api/users/me").status_code == 200  # nothing changed: still signed in
