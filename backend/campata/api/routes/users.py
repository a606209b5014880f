"""Users, their memberships, passwords and API tokens (platform admins only), plus
``/api/users/me`` for any signed-in user.

A token's secret appears once, in the answer to its creation; listings show its public prefix,
label, dates and state only. A password is never shown: an admin sets a new one
(``PUT /api/users/{name}/password``), which signs that user out of every browser.
"""

from __future__ import annotations

from collections.abc import Iterator
from contextlib import contextmanager
from datetime import UTC, datetime, timedelta

from fastapi import APIRouter, HTTPException, status
from pydantic import BaseModel, Field

from campata.auth import (
    DEFAULT_ORGANISATION,
    AuthError,
    InvalidMembershipError,
    InvalidOrganisationError,
    InvalidTokenLifetimeError,
    InvalidUserNameError,
    LastAdminError,
    OrganisationExistsError,
    OrganisationInUseError,
    OrganisationNotFoundError,
    Role,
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
from campata.auth.dependencies import AdminUser, AuthStoreDep, SignedInUser

router = APIRouter(prefix="/api/users", tags=["users"])

_STATUS_OF: dict[type[AuthError], int] = {
    UserExistsError: status.HTTP_409_CONFLICT,
    LastAdminError: status.HTTP_409_CONFLICT,
    OrganisationExistsError: status.HTTP_409_CONFLICT,
    OrganisationInUseError: status.HTTP_409_CONFLICT,
    UserNotFoundError: status.HTTP_404_NOT_FOUND,
    TokenNotFoundError: status.HTTP_404_NOT_FOUND,
    OrganisationNotFoundError: status.HTTP_404_NOT_FOUND,
    InvalidUserNameError: status.HTTP_422_UNPROCESSABLE_CONTENT,
    InvalidTokenLifetimeError: status.HTTP_422_UNPROCESSABLE_CONTENT,
    InvalidOrganisationError: status.HTTP_422_UNPROCESSABLE_CONTENT,
    InvalidMembershipError: status.HTTP_422_UNPROCESSABLE_CONTENT,
    WeakPasswordError: status.HTTP_422_UNPROCESSABLE_CONTENT,
    WrongPasswordError: status.HTTP_403_FORBIDDEN,
    SignInRefusedError: status.HTTP_401_UNAUTHORIZED,
    SignInLimitedError: status.HTTP_429_TOO_MANY_REQUESTS,
}


@contextmanager
def answers() -> Iterator[None]:
    """Turn the auth store's typed errors into HTTP answers carrying their message."""
    try:
        yield
    except AuthError as error:
        code = next((c for kind, c in _STATUS_OF.items() if isinstance(error, kind)), 400)
        headers = {"Retry-After": str(error.retry_after_s)} if isinstance(error, SignInLimitedError) else None
        raise HTTPException(code, detail=str(error), headers=headers) from None




class UserCreate(BaseModel):
    name: str = Field(min_length=1, max_length=64, pattern=r"^[A-Za-z0-9._@-]+$")
    role: Role
    """admin: a platform admin; another role: that role in ``organisation``."""
    organisation: str = Field(default=DEFAULT_ORGANISATION, max_length=64)
    password: str | None = Field(default=None, max_length=1024, description="To sign in on the pages (12+ characters).")


class UserUpdate(BaseModel):
    role: Role
    organisation: str = Field(default=DEFAULT_ORGANISATION, max_length=64)


class PasswordSet(BaseModel):
    password: str = Field(max_length=1024)


class MembershipPublic(BaseModel):
    organisation: str
    role: Role


class UserPublic(BaseModel):
    name: str
    role: Role | None = Field(description="admin for a platform admin, else the highest role held in an organisation.")
    platform_admin: bool
    memberships: list[MembershipPublic]
    has_password: bool
    created_at: datetime

    @classmethod
    def of(cls, user: User) -> UserPublic:
        return cls(name=user.name, role=user.role, platform_admin=user.platform_admin,
                   memberships=[MembershipPublic(organisation=m.organisation, role=m.role) for m in user.memberships],
                   has_password=user.has_password, created_at=user.created_at)


class UsersPublic(BaseModel):
    data: list[UserPublic]
    count: int


class TokenCreate(BaseModel):
    label: str = Field(default="", max_length=200)
    expires_in_days: float | None = Field(default=None, gt=0, le=3650)
    """Lifetime in days; None: valid until revoked."""


class TokenPublic(BaseModel):
    prefix: str
    user: str
    label: str
    created_at: datetime
    expires_at: datetime | None
    revoked_at: datetime | None
    last_used_at: datetime | None
    active: bool

    @classmethod
    def of(cls, info: TokenInfo) -> TokenPublic:
        return cls(
            prefix=info.prefix,
            user=info.user_name,
            label=info.label,
            created_at=info.created_at,
            expires_at=info.expires_at,
            revoked_at=info.revoked_at,
            last_used_at=info.last_used_at,
            active=info.active(datetime.now(UTC)),
        )


class TokenCreated(TokenPublic):
    token: str
    """The secret: shown this once, store it now."""


class TokensPublic(BaseModel):
    data: list[TokenPublic]
    count: int


@router.get("/me", response_model=UserPublic)
def read_user_me(user: SignedInUser) -> UserPublic:
    """The user the request's token or session cookie belongs to, with their organisations."""
    return UserPublic.of(user)


@router.get("", response_model=UsersPublic)
def read_users(admin: AdminUser, auth: AuthStoreDep) -> UsersPublic:
    users = [UserPublic.of(user) for user in auth.list_users()]
    return UsersPublic(data=users, count=len(users))


@router.post("", response_model=UserPublic, status_code=status.HTTP_201_CREATED)
def create_user(body: UserCreate, admin: AdminUser, auth: AuthStoreDep) -> UserPublic:
    with answers():
        if body.password is not None:  # checked before anything is stored
            from campata.auth.passwords import WeakPasswordError as Weak
            from campata.auth.passwords import check_new_password

            try:
                check_new_password(body.password, body.name)
            except Weak as error:
                raise WeakPasswordError(str(error)) from None
        user = auth.create_user(body.name, body.role, body.organisation)
        if body.password is not None:
            auth.set_password(body.name, body.password)
            user = auth.get_user(body.name)
        return UserPublic.of(user)


@router.get("/{name}", response_model=UserPublic)
def read_user(name: str, admin: AdminUser, auth: AuthStoreDep) -> UserPublic:
    with answers():
        return UserPublic.of(auth.get_user(name))


@router.patch("/{name}", response_model=UserPublic)
def update_user(name: str, body: UserUpdate, admin: AdminUser, auth: AuthStoreDep) -> UserPublic:
    with answers():
        return UserPublic.of(auth.set_role(name, body.role, body.organisation))


@router.delete("/{name}", status_code=status.HTTP_204_NO_CONTENT)
def delete_user(name: str, admin: AdminUser, auth: AuthStoreDep) -> None:
    """Remove a user and every token of theirs."""
    with answers():
        auth.delete_user(name)


@router.put("/{name}/password", status_code=status.HTTP_204_NO_CONTENT)
def update_user_password(name: str, body: PasswordSet, admin: AdminUser, auth: AuthStoreDep) -> None:
    """Reset the user's password (an admin): the user is signed out of every browser at once."""
    with answers():
        auth.set_password(name, body.password)


@router.get("/{name}/tokens", response_model=TokensPublic)
def read_tokens(name: str, admin: AdminUser, auth: AuthStoreDep) -> TokensPublic:
    with answers():
        tokens = [TokenPublic.of(info) for info in auth.list_tokens(name)]
    return TokensPublic(data=tokens, count=len(tokens))


@router.post("/{name}/tokens", response_model=TokenCreated, status_code=status.HTTP_201_CREATED)
def create_token(name: str, body: TokenCreate, admin: AdminUser, auth: AuthStoreDep) -> TokenCreated:
    """Issue a token for the user; the answer is the only place its secret ever appears."""
    lifetime = None if body.expires_in_days is None else timedelta(days=body.expires_in_days)
    with answers():
        issued = auth.create_token(name, label=body.label, expires_in=lifetime)
    return TokenCreated(token=issued.token, **TokenPublic.of(issued.info).model_dump())


@router.delete("/{name}/tokens/{prefix}", response_model=TokenPublic)
def revoke_token(name: str, prefix: str, admin: AdminUser, auth: AuthStoreDep) -> TokenPublic:
    """Revoke a token at once; it stays listed, marked revoked."""
    with answers():
        info = auth.get_token(prefix)
        if info.user_name != name:
            raise TokenNotFoundError(f"user {name!r} has no token with prefix {prefix!r}")
        return TokenPublic.of(auth.revoke_token(prefix))
