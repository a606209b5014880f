"""Organisations, users, memberships, passwords, API tokens and browser sessions in SQLite
(``settings.index_path``, WAL journal), created when missing and migrated from older installations
(:mod:`campata.auth.schema`).

The tables share the platform's index database with other parts of the platform; every service
process of a deployment opens the same file, so a token created by ``campata tokens create`` is
honoured by all of them at once, and a revocation (of a token or of a browser session) takes effect
on the next request.

Neither tokens nor session cookies are stored in clear (see :mod:`campata.auth.tokens` for the
digest), nor passwords (Argon2id, :mod:`campata.auth.passwords`).
"""

from __future__ import annotations

import re
import secrets
import sqlite3
import threading
import time
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from dataclasses import dataclass
from datetime import UTC, datetime, timedelta
from pathlib import Path

from campata.auth import passwords
from campata.auth.roles import Role
from campata.auth.schema import DEFAULT_ORGANISATION, migrate
from campata.auth.tokens import digests_match, new_token, parse_token, token_digest
from campata.config import Settings

LAST_USED_RESOLUTION = timedelta(minutes=1)
"""``last_used_at`` (tokens) and ``last_seen_at`` (sessions) are written at most this often, so
reads do not turn into writes."""

MEMBER_ROLES = (Role.VIEWER, Role.INSPECTOR, Role.MANAGER)
"""The roles a user holds in an organisation; ``admin`` is the platform's (every organisation)."""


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


class OrganisationExistsError(AuthError):
    """An organisation with that id already exists (maps to 409)."""


class OrganisationNotFoundError(AuthError):
    """No organisation with that id (maps to 404)."""


class InvalidOrganisationError(AuthError, ValueError):
    """An organisation id or title that is not allowed (maps to 422)."""


class OrganisationInUseError(AuthError):
    """The organisation still holds scenes, or is the default one (maps to 409)."""


class InvalidMembershipError(AuthError, ValueError):
    """A membership role that is not viewer, inspector or manager (maps to 422)."""


class WeakPasswordError(AuthError, ValueError):
    """A new password that does not meet :mod:`campata.auth.passwords`' policy (maps to 422)."""


class WrongPasswordError(AuthError):
    """The current password given to change it is wrong (maps to 403)."""


class SignInRefusedError(AuthError):
    """A sign-in with a wrong name or password (maps to 401), never saying which was wrong."""


class SignInLimitedError(AuthError):
    """Too many failed sign-ins for that name or from that address (maps to 429)."""

    def __init__(self, retry_after_s: int) -> None:
        super().__init__(f"too many failed sign-ins: try again in {retry_after_s} s")
        self.retry_after_s = retry_after_s


class InvalidTokenError(AuthError):
    """The presented token is malformed, unknown, expired or revoked (maps to 401).

    ``reason`` is one of ``malformed``, ``unknown``, ``expired``, ``revoked``; the HTTP answer
    tells the client only that the token is invalid or expired, never which users exist.
    """

    def __init__(self, reason: str) -> None:
        super().__init__(f"invalid token ({reason})")
        self.reason = reason


class InvalidSessionError(AuthError):
    """The session cookie is unknown, expired, idle too long or signed out (maps to 401)."""

    def __init__(self, reason: str) -> None:
        super().__init__(f"invalid session ({reason})")
        self.reason = reason


@dataclass(frozen=True)
class Membership:
    organisation: str
    role: Role


@dataclass(frozen=True)
class User:
    """An account of the platform: a name, the organisations it belongs to with a role in each, and
    whether it is a platform admin. Programs authenticate with API tokens, people with a password
    and the session cookie."""

    id: int
    name: str
    created_at: datetime
    platform_admin: bool = False
    memberships: tuple[Membership, ...] = ()
    has_password: bool = False

    @property
    def role(self) -> Role | None:
        """``admin`` for a platform admin, else the highest role held in any organisation (None
        when the user belongs to none)."""
        if self.platform_admin:
            return Role.ADMIN
        roles = [m.role for m in self.memberships]
        return max(roles, key=lambda role: role.rank) if roles else None

    def allows(self, required: Role) -> bool:
        """Whether the user holds ``required`` (or above) in at least one organisation."""
        role = self.role
        return role is not None and role.allows(required)

    def role_in(self, organisation: str) -> Role | None:
        """The user's role in ``organisation`` (``admin`` everywhere for a platform admin), or None."""
        if self.platform_admin:
            return Role.ADMIN
        return next((m.role for m in self.memberships if m.organisation == organisation), None)

    def organisations_with(self, required: Role) -> frozenset[str] | None:
        """The organisations where the user holds ``required`` or above; None means every one (a
        platform admin)."""
        if self.platform_admin:
            return None
        return frozenset(m.organisation for m in self.memberships if m.role.allows(required))


@dataclass(frozen=True)
class Organisation:
    id: str
    title: str
    created_at: datetime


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


@dataclass(frozen=True)
class BrowserSession:
    """A signed-in browser: ``secret`` goes in the session cookie, ``csrf`` is what the page sends
    back in the ``X-CSRF-Token`` header of its writes. Both are shown once, when signing in."""

    secret: str
    csrf: str
    user: User
    expires_at: datetime


@dataclass(frozen=True)
class SessionPolicy:
    """How long a browser stays signed in, and how many failed sign-ins are let through."""

    lifetime: timedelta = timedelta(hours=12)
    """From sign-in to the end of the session, whatever the activity."""
    idle: timedelta = timedelta(hours=2)
    """Without a request for this long, the session ends."""
    failure_window_s: float = 15 * 60.0
    failures_per_user: int = 5
    """Failed sign-ins for one name within the window before that name is refused for the rest of it."""
    failures_per_client: int = 20
    """Failed sign-ins from one address within the window (any names) before it is refused."""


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


_ORGANISATION_ID = re.compile(r"^[a-z0-9](?:[a-z0-9-]{0,62}[a-z0-9])?$")


def check_organisation_id(organisation: str) -> str:
    """An organisation id: 1-64 lower-case letters, digits and inner hyphens (``comune-napoli``).

    >>> check_organisation_id("anas")
    'anas'
    >>> check_organisation_id("Anas S.p.A.")
    Traceback (most recent call last):
    ...
    campata.auth.store.InvalidOrganisationError: organisation id 'Anas S.p.A.' must be 1-64 lower-case letters, digits and inner hyphens
    """
    if not _ORGANISATION_ID.match(organisation):
        raise InvalidOrganisationError(
            f"organisation id {organisation!r} must be 1-64 lower-case letters, digits and inner hyphens"
        )
    return organisation


def check_organisation_title(title: str) -> str:
    from campata.names import clean_text

    try:
        title = clean_text(title, "the organisation title")
    except ValueError as error:
        raise InvalidOrganisationError(str(error)) from None
    if not 1 <= len(title) <= 200:
        raise InvalidOrganisationError("the organisation title must be 1-200 characters")
    return title


def _member_role(role: Role) -> Role:
    if role not in MEMBER_ROLES:
        raise InvalidMembershipError(
            f"a role in an organisation is viewer, inspector or manager, not {role.value} "
            "(platform admins are made with the admin role, for every organisation)"
        )
    return role


def _log_name(name: str) -> str:
    """A name someone typed, safe to put in a log line (quoted, escaped, at most 64 characters)."""
    return repr(name[:64])


class AuthStore:
    """Organisations, users, tokens and sessions of one platform. Thread-safe: one connection
    guarded by a lock."""

    def __init__(self, path: Path, pepper: str, *, clock: Callable[[], datetime] = _now,
                 policy: SessionPolicy | None = None) -> None:
        """Open (and create or migrate when needed) the tables in ``path``; ``pepper`` is the server
        secret. ``clock`` gives the current UTC time (a fixed clock in tests of expiry)."""
        path.parent.mkdir(parents=True, exist_ok=True)
        self.path = path
        self.policy = policy or SessionPolicy()
        self._pepper = pepper
        self._clock = clock
        self._lock = threading.Lock()
        self._db = sqlite3.connect(path, check_same_thread=False, isolation_level=None, timeout=30.0)
        self._db.row_factory = sqlite3.Row
        self._db.execute("PRAGMA journal_mode=WAL")
        self._db.execute("PRAGMA foreign_keys=ON")
        self._db.execute("PRAGMA busy_timeout=30000")
        with self._transaction() as db:
            migrate(db, _iso(self._clock()))

    @classmethod
    def open(cls, settings: Settings) -> AuthStore:
        policy = SessionPolicy(lifetime=timedelta(hours=settings.session_hours),
                               idle=timedelta(minutes=settings.session_idle_minutes))
        return cls(settings.index_path, settings.secret_key, policy=policy)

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

    # ---- organisations -------------------------------------------------------------------------

    @staticmethod
    def _organisation(row: sqlite3.Row) -> Organisation:
        return Organisation(id=row["id"], title=row["title"], created_at=_parse(row["created_at"]))

    def create_organisation(self, organisation: str, title: str) -> Organisation:
        check_organisation_id(organisation)
        title = check_organisation_title(title)
        with self._transaction() as db:
            try:
                db.execute("INSERT INTO auth_organisations (id, title, created_at) VALUES (?, ?, ?)",
                           (organisation, title, _iso(self._clock())))
            except sqlite3.IntegrityError:
                raise OrganisationExistsError(f"organisation {organisation!r} already exists") from None
        return self.get_organisation(organisation)

    def list_organisations(self) -> list[Organisation]:
        return [self._organisation(r) for r in self._read("SELECT * FROM auth_organisations ORDER BY id")]

    def get_organisation(self, organisation: str) -> Organisation:
        rows = self._read("SELECT * FROM auth_organisations WHERE id = ?", (organisation,))
        if not rows:
            raise OrganisationNotFoundError(f"no organisation {organisation!r}")
        return self._organisation(rows[0])

    def rename_organisation(self, organisation: str, title: str) -> Organisation:
        title = check_organisation_title(title)
        with self._transaction() as db:
            if db.execute("UPDATE auth_organisations SET title = ? WHERE id = ?", (title, organisation)).rowcount == 0:
                raise OrganisationNotFoundError(f"no organisation {organisation!r}")
        return self.get_organisation(organisation)

    def delete_organisation(self, organisation: str, *, scene_count: int) -> None:
        """Remove an organisation and its memberships; refused for the default one and for one that
        still holds scenes (``scene_count``, from the index: delete or move them first)."""
        self.get_organisation(organisation)
        if organisation == DEFAULT_ORGANISATION:
            raise OrganisationInUseError("the default organisation cannot be removed")
        if scene_count:
            raise OrganisationInUseError(
                f"organisation {organisation!r} still holds {scene_count} scene(s): delete them first")
        with self._transaction() as db:
            db.execute("DELETE FROM auth_organisations WHERE id = ?", (organisation,))

    def organisation_members(self, organisation: str) -> list[tuple[str, Role]]:
        """(user name, role) of every member of the organisation, by name."""
        self.get_organisation(organisation)
        rows = self._read(
            "SELECT u.name, m.role FROM auth_memberships m JOIN auth_users u ON u.id = m.user_id"
            " WHERE m.organisation_id = ? ORDER BY u.name", (organisation,))
        return [(r["name"], Role(r["role"])) for r in rows]

    # ---- users ---------------------------------------------------------------------------------

    def _user(self, row: sqlite3.Row, db: sqlite3.Connection | None = None) -> User:
        query = "SELECT organisation_id, role FROM auth_memberships WHERE user_id = ? ORDER BY organisation_id"
        members = self._read(query, (row["id"],)) if db is None else db.execute(query, (row["id"],)).fetchall()
        return User(
            id=row["id"], name=row["name"], created_at=_parse(row["created_at"]),
            platform_admin=bool(row["platform_admin"]),
            memberships=tuple(Membership(m["organisation_id"], Role(m["role"])) for m in members),
            has_password=row["password_hash"] is not None,
        )

    def _user_row(self, db: sqlite3.Connection, name: str) -> sqlite3.Row:
        row = db.execute("SELECT * FROM auth_users WHERE name = ?", (name,)).fetchone()
        if row is None:
            raise UserNotFoundError(f"no user named {name!r}")
        return row

    def _organisation_row(self, db: sqlite3.Connection, organisation: str) -> None:
        if db.execute("SELECT 1 FROM auth_organisations WHERE id = ?", (organisation,)).fetchone() is None:
            raise OrganisationNotFoundError(f"no organisation {organisation!r}")

    def create_user(self, name: str, role: Role, organisation: str = DEFAULT_ORGANISATION) -> User:
        """A new user: a platform admin for ``role`` admin, else a member of ``organisation`` with
        ``role``."""
        check_user_name(name)
        with self._transaction() as db:
            if role is not Role.ADMIN:
                self._organisation_row(db, organisation)
            try:
                cursor = db.execute(
                    "INSERT INTO auth_users (name, platform_admin, created_at) VALUES (?, ?, ?)",
                    (name, int(role is Role.ADMIN), _iso(self._clock())),
                )
            except sqlite3.IntegrityError:
                raise UserExistsError(f"user {name!r} already exists") from None
            if role is not Role.ADMIN:
                db.execute("INSERT INTO auth_memberships (user_id, organisation_id, role) VALUES (?, ?, ?)",
                           (cursor.lastrowid, organisation, role.value))
            row = db.execute("SELECT * FROM auth_users WHERE id = ?", (cursor.lastrowid,)).fetchone()
            return self._user(row, db)

    def list_users(self, organisation: str | None = None) -> list[User]:
        """Every user, by name (only the members of ``organisation`` when given)."""
        if organisation is None:
            rows = self._read("SELECT * FROM auth_users ORDER BY name")
        else:
            self.get_organisation(organisation)
            rows = self._read(
                "SELECT u.* FROM auth_users u JOIN auth_memberships m ON m.user_id = u.id"
                " WHERE m.organisation_id = ? ORDER BY u.name", (organisation,))
        return [self._user(row) for row in rows]

    def get_user(self, name: str) -> User:
        rows = self._read("SELECT * FROM auth_users WHERE name = ?", (name,))
        if not rows:
            raise UserNotFoundError(f"no user named {name!r}")
        return self._user(rows[0])

    @staticmethod
    def _other_admins(db: sqlite3.Connection, user_id: int) -> int:
        return db.execute(
            "SELECT count(*) FROM auth_users WHERE platform_admin = 1 AND id != ?", (user_id,)
        ).fetchone()[0]

    def set_platform_admin(self, name: str, admin: bool) -> User:
        """Make a user a platform admin or take it back; refuses to demote the last admin."""
        with self._transaction() as db:
            row = self._user_row(db, name)
            if row["platform_admin"] and not admin and self._other_admins(db, row["id"]) == 0:
                raise LastAdminError(f"{name!r} is the only admin: make another admin first")
            db.execute("UPDATE auth_users SET platform_admin = ? WHERE id = ?", (int(admin), row["id"]))
            return self._user(db.execute("SELECT * FROM auth_users WHERE id = ?", (row["id"],)).fetchone(), db)

    def set_membership(self, name: str, organisation: str, role: Role) -> User:
        """Give a user ``role`` in ``organisation`` (added as a member when not one yet)."""
        _member_role(role)
        with self._transaction() as db:
            row = self._user_row(db, name)
            self._organisation_row(db, organisation)
            db.execute(
                "INSERT INTO auth_memberships (user_id, organisation_id, role) VALUES (?, ?, ?)"
                " ON CONFLICT (user_id, organisation_id) DO UPDATE SET role = excluded.role",
                (row["id"], organisation, role.value))
            return self._user(row, db)

    def remove_membership(self, name: str, organisation: str) -> User:
        with self._transaction() as db:
            row = self._user_row(db, name)
            self._organisation_row(db, organisation)
            db.execute("DELETE FROM auth_memberships WHERE user_id = ? AND organisation_id = ?",
                       (row["id"], organisation))
            return self._user(row, db)

    def set_role(self, name: str, role: Role, organisation: str = DEFAULT_ORGANISATION) -> User:
        """``admin``: make the user a platform admin. Another role: the user's role in
        ``organisation``, and no longer a platform admin (refused for the last admin)."""
        if role is Role.ADMIN:
            return self.set_platform_admin(name, True)
        with self._transaction() as db:
            row = self._user_row(db, name)
            if row["platform_admin"] and self._other_admins(db, row["id"]) == 0:
                raise LastAdminError(f"{name!r} is the only admin: make another admin first")
            self._organisation_row(db, organisation)
            db.execute(
                "INSERT INTO auth_memberships (user_id, organisation_id, role) VALUES (?, ?, ?)"
                " ON CONFLICT (user_id, organisation_id) DO UPDATE SET role = excluded.role",
                (row["id"], organisation, role.value))
            db.execute("UPDATE auth_users SET platform_admin = 0 WHERE id = ?", (row["id"],))
            return self._user(db.execute("SELECT * FROM auth_users WHERE id = ?", (row["id"],)).fetchone(), db)

    def delete_user(self, name: str) -> None:
        """Remove a user with their memberships, tokens and sessions; refuses to remove the last admin."""
        with self._transaction() as db:
            row = self._user_row(db, name)
            if row["platform_admin"] and self._other_admins(db, row["id"]) == 0:
                raise LastAdminError(f"{name!r} is the only admin: make another admin first")
            db.execute("DELETE FROM auth_tokens WHERE user_id = ?", (row["id"],))
            db.execute("DELETE FROM auth_sessions WHERE user_id = ?", (row["id"],))
            db.execute("DELETE FROM auth_memberships WHERE user_id = ?", (row["id"],))
            db.execute("DELETE FROM auth_users WHERE id = ?", (row["id"],))

    # ---- passwords -----------------------------------------------------------------------------

    def set_password(self, name: str, password: str) -> None:
        """Set a user's password (an admin's reset, or the user's own change once checked) and end
        every browser session of theirs: whoever knew the old password is signed out."""
        try:
            passwords.check_new_password(password, name)
        except passwords.WeakPasswordError as error:
            raise WeakPasswordError(str(error)) from None
        hashed = passwords.hash_password(password)  # slow: outside the lock
        with self._transaction() as db:
            row = self._user_row(db, name)
            db.execute("UPDATE auth_users SET password_hash = ?, password_changed_at = ? WHERE id = ?",
                       (hashed, _iso(self._clock()), row["id"]))
            db.execute("UPDATE auth_sessions SET revoked_at = coalesce(revoked_at, ?) WHERE user_id = ?",
                       (_iso(self._clock()), row["id"]))

    def change_password(self, name: str, current: str, new: str, client: str = "unknown") -> None:
        """The user's own change: ``current`` must be their password now. A wrong one counts as a
        failed sign-in of that name from ``client`` (so a stolen session cannot guess it freely)."""
        rows = self._read("SELECT password_hash FROM auth_users WHERE name = ?", (name,))
        if not rows:
            raise UserNotFoundError(f"no user named {name!r}")
        user_key = name.casefold()[:64]
        self._limit(user_key, client)
        hashed = rows[0]["password_hash"]
        if not passwords.verify_password(hashed or passwords.dummy_hash(), current) or hashed is None:
            with self._transaction() as db:
                db.execute("INSERT INTO auth_sign_in_failures (user_key, client, at) VALUES (?, ?, ?)",
                           (user_key, client, time.time()))
            raise WrongPasswordError("the current password is not right")
        self.set_password(name, new)

    # ---- sign-in and browser sessions ----------------------------------------------------------

    def _failures_since(self, db: sqlite3.Connection, column: str, key: str, since: float) -> tuple[int, float]:
        row = db.execute(f"SELECT count(*), min(at) FROM auth_sign_in_failures WHERE {column} = ? AND at >= ?",
                         (key, since)).fetchone()
        return row[0], row[1] or since

    def _limit(self, user_key: str, client: str) -> None:
        now = time.time()
        since = now - self.policy.failure_window_s
        with self._transaction() as db:
            db.execute("DELETE FROM auth_sign_in_failures WHERE at < ?", (since,))
            for column, key, allowed in (("user_key", user_key, self.policy.failures_per_user),
                                         ("client", client, self.policy.failures_per_client)):
                count, oldest = self._failures_since(db, column, key, since)
                if count >= allowed:
                    raise SignInLimitedError(max(1, int(oldest + self.policy.failure_window_s - now) + 1))

    def sign_in(self, name: str, password: str, client: str, log) -> BrowserSession:
        """Check a name and password and open a browser session. A wrong name or password is
        :class:`SignInRefusedError` (the same for both) and is counted against the name and the
        client address; past :class:`SessionPolicy`'s limits the attempt is refused before the
        password is even checked (:class:`SignInLimitedError`). Every refusal is logged on ``log``
        with the name (escaped) and the address, never the password."""
        user_key = name.casefold()[:64]
        try:
            self._limit(user_key, client)
        except SignInLimitedError:
            log.warning("sign-in refused (rate limit) for user %s from %s", _log_name(name), client)
            raise
        rows = self._read("SELECT * FROM auth_users WHERE name = ?", (name,))
        hashed = rows[0]["password_hash"] if rows else None
        matched = passwords.verify_password(hashed or passwords.dummy_hash(), password) and hashed is not None
        if not matched:
            with self._transaction() as db:
                db.execute("INSERT INTO auth_sign_in_failures (user_key, client, at) VALUES (?, ?, ?)",
                           (user_key, client, time.time()))
            reason = "unknown user" if not rows else ("no password set" if hashed is None else "wrong password")
            log.warning("sign-in failed for user %s from %s: %s", _log_name(name), client, reason)
            raise SignInRefusedError("wrong user name or password")
        if passwords.needs_rehash(hashed):
            rehashed = passwords.hash_password(password)
            with self._transaction() as db:
                db.execute("UPDATE auth_users SET password_hash = ? WHERE id = ?", (rehashed, rows[0]["id"]))
        secret, csrf = secrets.token_urlsafe(32), secrets.token_urlsafe(32)
        now = self._clock()
        expires_at = now + self.policy.lifetime
        with self._transaction() as db:
            db.execute("DELETE FROM auth_sign_in_failures WHERE user_key = ?", (user_key,))
            db.execute(
                "INSERT INTO auth_sessions (digest, user_id, csrf_digest, created_at, expires_at, last_seen_at)"
                " VALUES (?, ?, ?, ?, ?, ?)",
                (token_digest(secret, self._pepper), rows[0]["id"], token_digest(csrf, self._pepper),
                 _iso(now), _iso(expires_at), _iso(now)))
            db.execute("DELETE FROM auth_sessions WHERE expires_at < ?", (_iso(now - timedelta(days=1)),))
            user = self._user(rows[0], db)
        log.info("user %s signed in from %s", _log_name(name), client)
        return BrowserSession(secret=secret, csrf=csrf, user=user, expires_at=expires_at)

    def authenticate_session(self, secret: str) -> tuple[User, str]:
        """The user of a session cookie and the digest of its CSRF token; :class:`InvalidSessionError`
        when it is unknown, past its lifetime, idle too long or signed out."""
        if not (20 <= len(secret) <= 100):
            raise InvalidSessionError("unknown")
        rows = self._read(
            "SELECT s.id AS session_id, s.csrf_digest, s.expires_at, s.last_seen_at, s.revoked_at, u.*"
            " FROM auth_sessions s JOIN auth_users u ON u.id = s.user_id WHERE s.digest = ?",
            (token_digest(secret, self._pepper),))
        if not rows:
            raise InvalidSessionError("unknown")
        row = rows[0]
        now = self._clock()
        if row["revoked_at"] is not None:
            raise InvalidSessionError("signed-out")
        if now >= _parse(row["expires_at"]):
            raise InvalidSessionError("expired")
        last_seen = _parse(row["last_seen_at"])
        if now - last_seen >= self.policy.idle:
            raise InvalidSessionError("idle")
        if now - last_seen >= LAST_USED_RESOLUTION:
            try:
                with self._lock:
                    self._db.execute("UPDATE auth_sessions SET last_seen_at = ? WHERE id = ?",
                                     (_iso(now), row["session_id"]))
            except sqlite3.OperationalError:  # database busy: the bookkeeping waits for next time
                pass
        return self._user(row), row["csrf_digest"]

    def csrf_matches(self, csrf_digest: str, presented: str) -> bool:
        """Constant-time check of the ``X-CSRF-Token`` a page sent against its session's."""
        return digests_match(csrf_digest, presented, self._pepper)

    def sign_out(self, secret: str) -> None:
        """End the browser session of this cookie (nothing when it is unknown)."""
        with self._transaction() as db:
            db.execute("UPDATE auth_sessions SET revoked_at = coalesce(revoked_at, ?) WHERE digest = ?",
                       (_iso(self._clock()), token_digest(secret, self._pepper)))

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
        """Create a platform admin and its first token when the platform has no user at all, else
        None. Atomic across processes: of several services starting together, one creates it."""
        check_user_name(name)
        with self._transaction() as db:
            if db.execute("SELECT count(*) FROM auth_users").fetchone()[0] > 0:
                return None
            cursor = db.execute(
                "INSERT INTO auth_users (name, platform_admin, created_at) VALUES (?, 1, ?)",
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
