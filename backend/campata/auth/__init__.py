"""Access control: organisations, users with a role in each (viewer < inspector < manager),
platform admins, hashed API tokens for programs and password sign-in with a session cookie for
people.

- :mod:`campata.auth.roles`: the role ladder;
- :mod:`campata.auth.schema`: the tables, and the migration of an installation made before
  organisations (its data goes into :data:`~campata.auth.schema.DEFAULT_ORGANISATION`);
- :mod:`campata.auth.tokens`: token format and HMAC digest (pure);
- :mod:`campata.auth.passwords`: the password policy and Argon2id hashes (pure);
- :mod:`campata.auth.store`: organisations, users, memberships, tokens and browser sessions in the
  platform's SQLite index;
- :mod:`campata.auth.dependencies`: FastAPI aliases ``ViewerUser`` ... ``AdminUser`` (token or
  session cookie with its CSRF header) and :func:`~campata.auth.dependencies.ensure_first_admin`;
- :mod:`campata.auth.testing`: a user with a token in one call, for tests.

Which organisation's data a request may touch is :mod:`campata.services.access`.
"""

from campata.auth.roles import Role, UnknownRoleError
from campata.auth.schema import DEFAULT_ORGANISATION
from campata.auth.store import (
    AuthError,
    AuthStore,
    BrowserSession,
    InvalidMembershipError,
    InvalidOrganisationError,
    InvalidSessionError,
    InvalidTokenError,
    InvalidTokenLifetimeError,
    InvalidUserNameError,
    IssuedToken,
    LastAdminError,
    Membership,
    Organisation,
    OrganisationExistsError,
    OrganisationInUseError,
    OrganisationNotFoundError,
    SignInLimitedError,
    SignInRefusedError,
    TokenInfo,
    TokenNotFoundError,
    User,
    UserExistsError,
    UserNotFoundError,
    WeakPasswordError,
    WrongPasswordError,
)

__all__ = [
    "DEFAULT_ORGANISATION",
    "AuthError",
    "AuthStore",
    "BrowserSession",
    "InvalidMembershipError",
    "InvalidOrganisationError",
    "InvalidSessionError",
    "InvalidTokenError",
    "InvalidTokenLifetimeError",
    "InvalidUserNameError",
    "IssuedToken",
    "LastAdminError",
    "Membership",
    "Organisation",
    "OrganisationExistsError",
    "OrganisationInUseError",
    "OrganisationNotFoundError",
    "Role",
    "SignInLimitedError",
    "SignInRefusedError",
    "TokenInfo",
    "TokenNotFoundError",
    "UnknownRoleError",
    "User",
    "UserExistsError",
    "UserNotFoundError",
    "WeakPasswordError",
    "WrongPasswordError",
]
