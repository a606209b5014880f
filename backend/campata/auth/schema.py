"""The tables of :mod:`campata.auth` in the platform's index database, and the migration of an
installation made before organisations and passwords existed.

- ``auth_organisations``: the organisations (a road authority, a contractor); ``id`` is a short
  name such as ``anas`` that every scene refers to;
- ``auth_users``: accounts; ``platform_admin`` marks the platform's admins (organisations, users,
  backups, every scene), ``password_hash`` an Argon2id hash (:mod:`campata.auth.passwords`) or NULL
  for an account that signs in with API tokens only;
- ``auth_memberships``: a user's role (viewer, inspector or manager) in each of their organisations;
- ``auth_tokens``: API tokens for programs (:mod:`campata.auth.tokens`);
- ``auth_sessions``: signed-in browsers (the session cookie), stored as digests like the tokens;
- ``auth_sign_in_failures``: recent failed sign-ins, for the rate limit shared by every process.

Migration (:func:`migrate`, run by every :class:`~campata.auth.store.AuthStore` at open, in one
``BEGIN IMMEDIATE`` transaction, so of several processes starting together one migrates and the
others find it done): an ``auth_users`` table with the old ``role`` column becomes a member of the
default organisation (:data:`DEFAULT_ORGANISATION`) with that role, or a platform admin for
``admin``; its tokens keep working. The default organisation is created on every installation.
"""

from __future__ import annotations

import sqlite3

DEFAULT_ORGANISATION = "default"
"""The organisation existing data goes into when an installation made before organisations is
opened, and where scenes go when nobody names one (the CLI's imports, the demo scene)."""

DEFAULT_ORGANISATION_TITLE = "Default organisation"

TABLES = """
CREATE TABLE IF NOT EXISTS auth_organisations (
    id TEXT PRIMARY KEY,
    title TEXT NOT NULL,
    created_at TEXT NOT NULL
);
CREATE TABLE IF NOT EXISTS auth_users (
    id INTEGER PRIMARY KEY,
    name TEXT NOT NULL UNIQUE,
    created_at TEXT NOT NULL,
    platform_admin INTEGER NOT NULL DEFAULT 0,
    password_hash TEXT,
    password_changed_at TEXT
);
CREATE TABLE IF NOT EXISTS auth_memberships (
    user_id INTEGER NOT NULL REFERENCES auth_users(id) ON DELETE CASCADE,
    organisation_id TEXT NOT NULL REFERENCES auth_organisations(id) ON DELETE CASCADE,
    role TEXT NOT NULL CHECK (role IN ('viewer', 'inspector', 'manager')),
    PRIMARY KEY (user_id, organisation_id)
);
CREATE INDEX IF NOT EXISTS auth_memberships_by_organisation ON auth_memberships(organisation_id);
CREATE TABLE IF NOT EXISTS auth_tokens (
    id INTEGER PRIMARY KEY,
    prefix TEXT NOT NULL UNIQUE,
    digest TEXT NOT NULL,
    user_id INTEGER NOT NULL REFERENCES auth_users(id) ON DELETE CASCADE,
    label TEXT NOT NULL DEFAULT '',
    created_at TEXT NOT NULL,
    expires_at TEXT,
    revoked_at TEXT,
    last_used_at TEXT
);
CREATE INDEX IF NOT EXISTS auth_tokens_user ON auth_tokens(user_id);
CREATE TABLE IF NOT EXISTS auth_sessions (
    id INTEGER PRIMARY KEY,
    digest TEXT NOT NULL UNIQUE,
    user_id INTEGER NOT NULL REFERENCES auth_users(id) ON DELETE CASCADE,
    csrf_digest TEXT NOT NULL,
    created_at TEXT NOT NULL,
    expires_at TEXT NOT NULL,
    last_seen_at TEXT NOT NULL,
    revoked_at TEXT
);
CREATE INDEX IF NOT EXISTS auth_sessions_user ON auth_sessions(user_id);
CREATE TABLE IF NOT EXISTS auth_sign_in_failures (
    id INTEGER PRIMARY KEY,
    user_key TEXT NOT NULL,
    client TEXT NOT NULL,
    at REAL NOT NULL
);
CREATE INDEX IF NOT EXISTS auth_sign_in_failures_by_user ON auth_sign_in_failures(user_key, at);
CREATE INDEX IF NOT EXISTS auth_sign_in_failures_by_client ON auth_sign_in_failures(client, at);
"""


def _columns(db: sqlite3.Connection, table: str) -> set[str]:
    return {row[1] for row in db.execute(f"PRAGMA table_info({table})")}


def migrate(db: sqlite3.Connection, now_iso: str) -> None:
    """Bring the auth tables of ``db`` to the current shape, inside the caller's write transaction."""
    legacy_users = "role" in _columns(db, "auth_users")
    if legacy_users:
        # Before organisations: auth_users(id, name, role, created_at).
        db.execute("ALTER TABLE auth_users ADD COLUMN platform_admin INTEGER NOT NULL DEFAULT 0")
        db.execute("ALTER TABLE auth_users ADD COLUMN password_hash TEXT")
        db.execute("ALTER TABLE auth_users ADD COLUMN password_changed_at TEXT")
    for statement in TABLES.split(";"):
        if statement.strip():
            db.execute(statement)
    db.execute(
        "INSERT OR IGNORE INTO auth_organisations (id, title, created_at) VALUES (?, ?, ?)",
        (DEFAULT_ORGANISATION, DEFAULT_ORGANISATION_TITLE, now_iso),
    )
    if legacy_users:
        db.execute("UPDATE auth_users SET platform_admin = 1 WHERE role = 'admin'")
        db.execute(
            "INSERT OR IGNORE INTO auth_memberships (user_id, organisation_id, role)"
            " SELECT id, ?, role FROM auth_users WHERE role != 'admin'",
            (DEFAULT_ORGANISATION,),
        )
        db.execute("ALTER TABLE auth_users DROP COLUMN role")
