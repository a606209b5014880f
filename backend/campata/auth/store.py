"""Users and API tokens in SQLite (``settings.index_path``, WAL journal), created when missing.

Tables ``auth_users`` and ``auth_tokens`` share the platform's index database with other parts of the
platform; every service process of a deployment opens the same file, so a token created by
``campata tokens create`` is honoured by all of them at once, and a revocation takes effect on the
next request.

Tokens are never stored in clear: see :mod:`campata.auth.tokens` for the format and the digest.
"""

from __future__ import annotations

import sqlite3
import threading
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from dataclasses import dataclass
from datetime import UTC, datetime, timedelta
from pathlib import Path

from campata.auth.roles import Role
from campata.auth.tokens import digests_match, new_token, parse_token, token_digest
from campata.config import Settings

_SCHEMA = """
CREATE TABLE IF NOT EXISTS auth_users (
    id INTEGER PRIMARY KEY,
    name TEXT NOT NULL UNIQUE,
    role TEXT NOT NULL CHECK (role IN ('viewer', 'inspector', 'manager', 'admin')),
    created_at TEXT NOT NULL
);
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
"""

LAST_USED_RESOLUTION = timedelta(minutes=1)
"""``last_used_at`` is written at most this often per token, so reads do not turn into writes."""


class AuthError(Exception):
    """Base of the user and token errors."""


class UserExistsError(AuthError):
    """A user with that name already exists (maps to 409)."""


class UserNotFoundError(AuthError):
    """No user with that name or id (maps to 404)."""


class TokenNotFoundError(AuthError):
    """No token with that prefix (maps to 404)."""


class LastAdminError(AuthError):
    """The change would leave the platform without an admin (maps to 409)."""


class InvalidUserNameError(AuthError, ValueError):
    """A user name that is empty, too long or has characters outside [A-Za-z0-9._@-] (maps to 422)."""


class InvalidTokenLifetimeError(AuthError, ValueError):
    """A token lifetime that is zero or negative (maps to 422)."""


class InvalidTokenError(AuthError):
    """The presented token is malformed, unknown, expired or revoked (maps to 401).

    ``reason`` is one of ``malformed``, ``unknown``, ``expired``, ``revoked``; the HTTP answer
    tells the client only that the token is invalid or expired, never which users exist.
    """

    def __init__(self, reason: str) -> None:
        super().__init__(f"invalid token ({reason})")
        self.reason = reason


@dataclass(frozen=True)
class User:
    """An account of the platform: a name and a role. Users authenticate with API tokens."""

    id: int
    name: str
    role: Role
    created_at: datetime

    def allows(self, required: Role) -> bool:
        return self.role.allows(required)


@dataclass(frozen=True)
class TokenInfo:
    """What may be shown about a stored token: never its secret or digest."""

    prefix: str
    user_name: str
    label: str
    created_at: datetime
    expires_at: datetime | None
    revoked_at: datetime | None
    last_used_at: datetime | None

    def active(self, now: datetime) -> bool:
        return self.revoked_at is None and (self.expires_at is None or now < self.expires_at)


@dataclass(frozen=True)
class IssuedToken:
    """A token just created: ``token`` is the secret, shown to its owner this once."""

    token: str
    info: TokenInfo


def _now() -> datetime:
    return datetime.now(UTC)


def _iso(moment: datetime | None) -> str | None:
    return None if moment is None else moment.astimezone(UTC).isoformat(timespec="microseconds")


def _parse(text: str | None) -> datetime | None:
    return None if text is None else datetime.fromisoformat(text)


_NAME_CHARS = set("abcdefghijklmnopqrstuvwxyzABCDEFGHIJKLMNOPQRSTUVWXYZ0123456789._@-")


RESERVED_NAMES = frozenset({"me"})
"""Names that are paths of the users API (``/api/users/me``), not users."""


def check_user_name(name: str) -> str:
    """A user name: 1-64 characters among letters, digits and ``. _ @ -``, not a reserved name.

    >>> check_user_name("ada.lovelace@example.org")
    'ada.lovelace@example.org'
    >>> check_user_name("drop table")
    Traceback (most recent call last):
    ...
    campata.auth.store.InvalidUserNameError: user name 'drop table' must be 1-64 characters among letters, digits and . _ @ -
    """
    if not (1 <= len(name) <= 64) or not set(name) <= _NAME_CHARS:
        raise InvalidUserNameError(
            f"user name {name!r} must be 1-64 characters among letters, digits and . _ @ -"
        )
    if name.lower() in RESERVED_NAMES:
        raise InvalidUserNameError(f"user name {name!r} is reserved")
    return name


class AuthStore:
    """Users and tokens of one platform. Thread-safe: one connection guarded by a lock."""

    def __init__(self, path: Path, pepper: str, *, clock: Callable[[], datetime] = _now) -> None:
        """Open (and create when missing) the tables in ``path``; ``pepper`` is the server secret.
        ``clock`` gives the current UTC time (a fixed clock in tests of expiry)."""
        path.parent.mkdir(parents=True, exist_ok=True)
        self.path = path
        self._pepper = pepper
        self._clock = clock
        self._lock = threading.Lock()
        self._db = sqlite3.connect(path, check_same_thread=False, isolation_level=None, timeout=30.0)
        self._db.row_factory = sqlite3.Row
        self._db.execute("PRAGMA journal_mode=WAL")
        self._db.execute("PRAGMA foreign_keys=ON")
        self._db.execute("PRAGMA busy_timeout=30000")
        with self._transaction() as db:
            for statement in _SCHEMA.split(";"):
                if statement.strip():
                    db.execute(statement)

    @classmethod
    def open(cls, settings: Settings) -> AuthStore:
        return cls(settings.index_path, settings.secret_key)

    def close(self) -> None:
        with self._lock:
            self._db.close()

    @contextmanager
    def _transaction(self) -> Iterator[sqlite3.Connection]:
        """One write transaction, taken with BEGIN IMMEDIATE so concurrent processes serialise."""
        with self._lock:
            self._db.execute("BEGIN IMMEDIATE")
            try:
                yield self._db
            except BaseException:
                self._db.execute("ROLLBACK")
                raise
            self._db.execute("COMMIT")

    def _read(self, sql: str, params: tuple = ()) -> list[sqlite3.Row]:
        with self._lock:
            return self._db.execute(sql, params).fetchall()

    # ---- users ---------------------------------------------------------------------------------

    @staticmethod
    def _user(row: sqlite3.Row) -> User:
        return User(id=row["id"], name=row["name"], role=Role(row["role"]), created_at=_parse(row["created_at"]))

    def create_user(self, name: str, role: Role) -> User:
        check_user_name(name)
        with self._transaction() as db:
            try:
                cursor = db.execute(
                    "INSERT INTO auth_users (name, role, created_at) VALUES (?, ?, ?)",
                    (name, role.value, _iso(self._clock())),
                )
            except sqlite3.IntegrityError:
                raise UserExistsError(f"user {name!r} already exists") from None
            row = db.execute("SELECT * FROM auth_users WHERE id = ?", (cursor.lastrowid,)).fetchone()
        return self._user(row)

    def list_users(self) -> list[User]:
        return [self._user(row) for row in self._read("SELECT * FROM auth_users ORDER BY name")]

    def get_user(self, name: str) -> User:
        rows = self._read("SELECT * FROM auth_users WHERE name = ?", (name,))
        if not rows:
            raise UserNotFoundError(f"no user named {name!r}")
        return self._user(rows[0])

    @staticmethod
    def _other_admins(db: sqlite3.Connection, user_id: int) -> int:
        return db.execute(
            "SELECT count(*) FROM auth_users WHERE role = 'admin' AND id != ?", (user_id,)
        ).fetchone()[0]

    def set_role(self, name: str, role: Role) -> User:
        """Change a user's role; refuses to demote the last admin."""
        with self._transaction() as db:
            row = db.execute("SELECT * FROM auth_users WHERE name = ?", (name,)).fetchone()
            if row is None:
                raise UserNotFoundError(f"no user named {name!r}")
            if row["role"] == "admin" and role is not Role.ADMIN and self._other_admins(db, row["id"]) == 0:
                raise LastAdminError(f"{name!r} is the only admin: make another admin first")
            db.execute("UPDATE auth_users SET role = ? WHERE id = ?", (role.value, row["id"]))
            row = db.execute("SELECT * FROM auth_users WHERE id = ?", (row["id"],)).fetchone()
        return self._user(row)

    def delete_user(self, name: str) -> None:
        """Remove a user and all their tokens; refuses to remove the last admin."""
        with self._transaction() as db:
            row = db.execute("SELECT * FROM auth_users WHERE name = ?", (name,)).fetchone()
            if row is None:
                raise UserNotFoundError(f"no user named {name!r}")
            if row["role"] == "admin" and self._other_admins(db, row["id"]) == 0:
                raise LastAdminError(f"{name!r} is the only admin: make another admin first")
            db.execute("DELETE FROM auth_tokens WHERE user_id = ?", (row["id"],))
            db.execute("DELETE FROM auth_users WHERE id = ?", (row["id"],))

    # ---- tokens --------------------------------------------------------------------------------

    @staticmethod
    def _token_info(row: sqlite3.Row) -> TokenInfo:
        return TokenInfo(
            prefix=row["prefix"],
            user_name=row["user_name"],
            label=row["label"],
            created_at=_parse(row["created_at"]),
            expires_at=_parse(row["expires_at"]),
            revoked_at=_parse(row["revoked_at"]),
            last_used_at=_parse(row["last_used_at"]),
        )

    _TOKEN_SELECT = (
        "SELECT t.*, u.name AS user_name FROM auth_tokens t JOIN auth_users u ON u.id = t.user_id"
    )

    def create_token(
        self, user_name: str, *, label: str = "", expires_in: timedelta | None = None
    ) -> IssuedToken:
        """Issue a token for a user; ``expires_in`` None means it lasts until revoked."""
        if expires_in is not None and expires_in <= timedelta(0):
            raise InvalidTokenLifetimeError(f"a token's lifetime must be positive, not {expires_in}")
        with self._transaction() as db:
            user = db.execute("SELECT id FROM auth_users WHERE name = ?", (user_name,)).fetchone()
            if user is None:
                raise UserNotFoundError(f"no user named {user_name!r}")
            token, row = self._insert_token(db, user["id"], label, expires_in)
        return IssuedToken(token=token, info=self._token_info(row))

    def _insert_token(
        self, db: sqlite3.Connection, user_id: int, label: str, expires_in: timedelta | None
    ) -> tuple[str, sqlite3.Row]:
        now = self._clock()
        while True:
            token = new_token()
            prefix = parse_token(token)
            try:
                db.execute(
                    "INSERT INTO auth_tokens (prefix, digest, user_id, label, created_at, expires_at)"
                    " VALUES (?, ?, ?, ?, ?, ?)",
                    (
                        prefix,
                        token_digest(token, self._pepper),
                        user_id,
                        label,
                        _iso(now),
                        _iso(now + expires_in) if expires_in is not None else None,
                    ),
                )
                break
            except sqlite3.IntegrityError:  # a 72-bit prefix collision: draw again
                continue
        return token, db.execute(self._TOKEN_SELECT + " WHERE t.prefix = ?", (prefix,)).fetchone()

    def bootstrap_admin(self, name: str = "admin") -> IssuedToken | None:
        """Create an admin and its first token when the platform has no user at all, else None.
        Atomic across processes: of several services starting together, one creates it."""
        check_user_name(name)
        with self._transaction() as db:
            if db.execute("SELECT count(*) FROM auth_users").fetchone()[0] > 0:
                return None
            cursor = db.execute(
                "INSERT INTO auth_users (name, role, created_at) VALUES (?, 'admin', ?)",
                (name, _iso(self._clock())),
            )
            token, row = self._insert_token(db, cursor.lastrowid, "first admin token", None)
        return IssuedToken(token=token, info=self._token_info(row))

    def list_tokens(self, user_name: str | None = None) -> list[TokenInfo]:
        if user_name is None:
            rows = self._read(self._TOKEN_SELECT + " ORDER BY t.created_at")
        else:
            self.get_user(user_name)
            rows = self._read(self._TOKEN_SELECT + " WHERE u.name = ? ORDER BY t.created_at", (user_name,))
        return [self._token_info(row) for row in rows]

    def get_token(self, prefix: str) -> TokenInfo:
        rows = self._read(self._TOKEN_SELECT + " WHERE t.prefix = ?", (prefix,))
        if not rows:
            raise TokenNotFoundError(f"no token with prefix {prefix!r}")
        return self._token_info(rows[0])

    def revoke_token(self, prefix: str) -> TokenInfo:
        """Revoke a token; revoking it again keeps the first revocation time."""
        with self._transaction() as db:
            cursor = db.execute(
                "UPDATE auth_tokens SET revoked_at = coalesce(revoked_at, ?) WHERE prefix = ?",
                (_iso(self._clock()), prefix),
            )
            if cursor.rowcount == 0:
                raise TokenNotFoundError(f"no token with prefix {prefix!r}")
        return self.get_token(prefix)

    def authenticate(self, token: str) -> User:
        """The user a presented token belongs to. Raises InvalidTokenError otherwise."""
        prefix = parse_token(token)
        if prefix is None:
            raise InvalidTokenError("malformed")
        rows = self._read(
            "SELECT t.digest, t.expires_at, t.revoked_at, t.last_used_at, t.id AS token_id, u.*"
            " FROM auth_tokens t JOIN auth_users u ON u.id = t.user_id WHERE t.prefix = ?",
            (prefix,),
        )
        if not rows or not digests_match(rows[0]["digest"], token, self._pepper):
            raise InvalidTokenError("unknown")
        row = rows[0]
        now = self._clock()
        if row["revoked_at"] is not None:
            raise InvalidTokenError("revoked")
        expires_at = _parse(row["expires_at"])
        if expires_at is not None and now >= expires_at:
            raise InvalidTokenError("expired")
        last_used = _parse(row["last_used_at"])
        if last_used is None or now - last_used >= LAST_USED_RESOLUTION:
            try:
                with self._lock:
                    self._db.execute(
                        "UPDATE auth_tokens SET last_used_at = ? WHERE id = ?", (_iso(now), row["token_id"])
                    )
            except sqlite3.OperationalError:  # database busy: the bookkeeping waits for next time
                pass
        return self._user(row)
