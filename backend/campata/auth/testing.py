"""Helpers for tests and scripts that need a user with a token in a given platform."""

from __future__ import annotations

from datetime import timedelta

from campata.auth.roles import Role
from campata.auth.store import AuthStore, User, UserNotFoundError
from campata.config import Settings


def create_user_with_token(
    settings: Settings,
    name: str,
    role: Role | str,
    *,
    expires_in: timedelta | None = None,
) -> tuple[User, str]:
    """Create user ``name`` with ``role`` (or reuse it when it exists with that role) and issue a
    token; returns the user and the token secret."""
    role = Role.parse(role) if isinstance(role, str) else role
    store = AuthStore.open(settings)
    try:
        try:
            user = store.get_user(name)
            if user.role is not role:
                user = store.set_role(name, role)
        except UserNotFoundError:
            user = store.create_user(name, role)
        issued = store.create_token(name, label="test", expires_in=expires_in)
    finally:
        store.close()
    return user, issued.token


def bearer(token: str) -> dict[str, str]:
    """The request header carrying ``token``."""
    return {"Authorization": f"Bearer {token}"}
