"""Users and tokens in SQLite: roles, expiry, revocation, and no secret ever stored in clear."""

from __future__ import annotations

import sqlite3
from datetime import UTC, datetime, timedelta

import pytest

from campata.auth import (
    AuthStore,
    InvalidTokenError,
    InvalidTokenLifetimeError,
    InvalidUserNameError,
    LastAdminError,
    Role,
    TokenNotFoundError,
    UserExistsError,
    UserNotFoundError,
)
from campata.auth.tokens import token_digest
from campata.config import Settings


def test_roles_are_ordered_viewer_inspector_manager_admin():
    ladder = [Role.VIEWER, Role.INSPECTOR, Role.MANAGER, Role.ADMIN]
    for i, lower in enumerate(ladder):
        for higher in ladder[i:]:
            assert higher.allows(lower)
        for above in ladder[i + 1 :]:
            assert not lower.allows(above)


def test_a_token_authenticates_its_user(auth_store: AuthStore):
    auth_store.create_user("ada", Role.INSPECTOR)
    issued = auth_store.create_token("ada", label="phone")
    user = auth_store.authenticate(issued.token)
    assert (user.name, user.role) == ("ada", Role.INSPECTOR)
    assert issued.info.label == "phone" and issued.info.expires_at is None


def test_tokens_are_random_and_distinct(auth_store: AuthStore):
    auth_store.create_user("ada", Role.VIEWER)
    tokens = {auth_store.create_token("ada").token for _ in range(50)}
    assert len(tokens) == 50
    assert all(len(token) == 4 + 12 + 1 + 43 for token in tokens)


def test_the_database_holds_no_token_in_clear(settings: Settings, auth_store: AuthStore):
    auth_store.create_user("ada", Role.ADMIN)
    issued = auth_store.create_token("ada")
    secret = issued.token[len("cmp_") + 12 + 1 :]
    auth_store.close()
    raw = b"".join(
        path.read_bytes() for path in settings.index_path.parent.glob(settings.index_path.name + "*")
    )
    assert issued.token.encode() not in raw
    assert secret.encode() not in raw
    with sqlite3.connect(settings.index_path) as db:
        (digest,) = db.execute("SELECT digest FROM auth_tokens").fetchone()
    # The stored value is the HMAC-SHA-256 of the token keyed by the server secret (RFC 2104).
    import hashlib
    import hmac

    assert digest == hmac.new(settings.secret_key.encode(), issued.token.encode(), hashlib.sha256).hexdigest()
    assert digest == token_digest(issued.token, settings.secret_key)


def test_a_token_does_not_survive_a_change_of_server_secret(settings: Settings, auth_store: AuthStore):
    auth_store.create_user("ada", Role.VIEWER)
    token = auth_store.create_token("ada").token
    other = AuthStore(settings.index_path, "another-server-secret")
    try:
        with pytest.raises(InvalidTokenError) as caught:
            other.authenticate(token)
        assert caught.value.reason == "unknown"
    finally:
        other.close()


@pytest.mark.parametrize(
    "presented",
    ["", "hello", "cmp_short_abc", "Bearer cmp_", "cmp_" + "A" * 12 + "_" + "B" * 43],
)
def test_malformed_or_unknown_tokens_are_refused(auth_store: AuthStore, presented: str):
    auth_store.create_user("ada", Role.VIEWER)
    auth_store.create_token("ada")
    with pytest.raises(InvalidTokenError):
        auth_store.authenticate(presented)


def test_a_token_with_the_right_prefix_but_wrong_secret_is_refused(auth_store: AuthStore):
    auth_store.create_user("ada", Role.VIEWER)
    token = auth_store.create_token("ada").token
    forged = token[:-1] + ("A" if token[-1] != "A" else "B")
    with pytest.raises(InvalidTokenError) as caught:
        auth_store.authenticate(forged)
    assert caught.value.reason == "unknown"


def test_a_token_expires_at_its_lifetime(settings: Settings):
    now = [datetime(2026, 3, 1, 12, 0, tzinfo=UTC)]
    store = AuthStore(settings.index_path, settings.secret_key, clock=lambda: now[0])
    try:
        store.create_user("ada", Role.VIEWER)
        issued = store.create_token("ada", expires_in=timedelta(days=2))
        assert issued.info.expires_at == datetime(2026, 3, 3, 12, 0, tzinfo=UTC)
        now[0] = datetime(2026, 3, 3, 11, 59, 59, tzinfo=UTC)
        assert store.authenticate(issued.token).name == "ada"
        now[0] = datetime(2026, 3, 3, 12, 0, tzinfo=UTC)
        with pytest.raises(InvalidTokenError) as caught:
            store.authenticate(issued.token)
        assert caught.value.reason == "expired"
    finally:
        store.close()


def test_a_token_lifetime_must_be_positive(auth_store: AuthStore):
    auth_store.create_user("ada", Role.VIEWER)
    with pytest.raises(InvalidTokenLifetimeError):
        auth_store.create_token("ada", expires_in=timedelta(0))


def test_a_revoked_token_stops_working_and_others_keep_working(auth_store: AuthStore):
    auth_store.create_user("ada", Role.VIEWER)
    first = auth_store.create_token("ada")
    second = auth_store.create_token("ada")
    revoked = auth_store.revoke_token(first.info.prefix)
    assert revoked.revoked_at is not None
    with pytest.raises(InvalidTokenError) as caught:
        auth_store.authenticate(first.token)
    assert caught.value.reason == "revoked"
    assert auth_store.authenticate(second.token).name == "ada"
    # Revoking twice keeps the first revocation time.
    assert auth_store.revoke_token(first.info.prefix).revoked_at == revoked.revoked_at


def test_revoking_an_unknown_prefix_is_an_error(auth_store: AuthStore):
    with pytest.raises(TokenNotFoundError):
        auth_store.revoke_token("nosuchprefix")


def test_a_revocation_made_by_another_process_applies_at_once(settings: Settings, auth_store: AuthStore):
    auth_store.create_user("ada", Role.VIEWER)
    issued = auth_store.create_token("ada")
    assert auth_store.authenticate(issued.token).name == "ada"
    other = AuthStore.open(settings)
    other.revoke_token(issued.info.prefix)
    other.close()
    with pytest.raises(InvalidTokenError):
        auth_store.authenticate(issued.token)


def test_user_names_are_unique_and_checked(auth_store: AuthStore):
    auth_store.create_user("ada", Role.VIEWER)
    with pytest.raises(UserExistsError):
        auth_store.create_user("ada", Role.ADMIN)
    with pytest.raises(InvalidUserNameError):
        auth_store.create_user("robert'); DROP TABLE auth_users;--", Role.VIEWER)
    with pytest.raises(InvalidUserNameError):
        auth_store.create_user("", Role.VIEWER)
    with pytest.raises(InvalidUserNameError, match="reserved"):
        auth_store.create_user("me", Role.VIEWER)  # /api/users/me is the caller's own record
    assert [user.name for user in auth_store.list_users()] == ["ada"]


def test_removing_a_user_removes_their_tokens(auth_store: AuthStore):
    auth_store.create_user("root", Role.ADMIN)
    auth_store.create_user("ada", Role.INSPECTOR)
    token = auth_store.create_token("ada").token
    auth_store.delete_user("ada")
    with pytest.raises(UserNotFoundError):
        auth_store.get_user("ada")
    with pytest.raises(InvalidTokenError):
        auth_store.authenticate(token)
    assert auth_store.list_tokens() == []


def test_the_last_admin_cannot_be_demoted_or_removed(auth_store: AuthStore):
    auth_store.create_user("root", Role.ADMIN)
    with pytest.raises(LastAdminError):
        auth_store.set_role("root", Role.MANAGER)
    with pytest.raises(LastAdminError):
        auth_store.delete_user("root")
    auth_store.create_user("second", Role.ADMIN)
    assert auth_store.set_role("root", Role.VIEWER).role is Role.VIEWER
    with pytest.raises(LastAdminError):
        auth_store.delete_user("second")


def test_a_role_change_applies_to_existing_tokens(auth_store: AuthStore):
    auth_store.create_user("root", Role.ADMIN)
    auth_store.create_user("ada", Role.VIEWER)
    token = auth_store.create_token("ada").token
    auth_store.set_role("ada", Role.MANAGER)
    assert auth_store.authenticate(token).role is Role.MANAGER


def test_the_first_admin_is_created_only_on_an_empty_platform(auth_store: AuthStore):
    issued = auth_store.bootstrap_admin()
    assert issued is not None
    assert auth_store.authenticate(issued.token).role is Role.ADMIN
    assert auth_store.bootstrap_admin() is None
    assert [user.name for user in auth_store.list_users()] == ["admin"]


def test_the_store_uses_a_write_ahead_log(settings: Settings, auth_store: AuthStore):
    with sqlite3.connect(settings.index_path) as db:
        assert db.execute("PRAGMA journal_mode").fetchone()[0] == "wal"
