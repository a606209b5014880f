"""Access control: users with roles (viewer < inspector < manager < admin) and hashed API tokens.

- :mod:`campata.auth.roles`: the role ladder;
- :mod:`campata.auth.tokens`: token format and HMAC digest (pure);
- :mod:`campata.auth.store`: users and tokens in the platform's SQLite index;
- :mod:`campata.auth.dependencies`: FastAPI aliases ``ViewerUser`` ... ``AdminUser`` and
  :func:`~campata.auth.dependencies.ensure_first_admin`;
- :mod:`campata.auth.testing`: a user with a token in one call, for tests.
"""

from campata.auth.roles import Role, UnknownRoleError
from campata.auth.store import (
    AuthError,
    AuthStore,
    InvalidTokenError,
    InvalidTokenLifetimeError,
    InvalidUserNameError,
    IssuedToken,
    LastAdminError,
    TokenInfo,
    TokenNotFoundError,
    User,
    UserExistsError,
    UserNotFoundError,
)

__all__ = [
    "AuthError",
    "AuthStore",
    "InvalidTokenError",
    "InvalidTokenLifetimeError",
    "InvalidUserNameError",
    "IssuedToken",
    "LastAdminError",
    "Role",
    "TokenInfo",
    "TokenNotFoundError",
    "UnknownRoleError",
    "User",
    "UserExistsError",
    "UserNotFoundError",
]
