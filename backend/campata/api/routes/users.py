"""Users and their API tokens (admin only), plus ``/api/users/me`` for any signed-in user.

A token's secret appears once, in the answer to its creation; listings show its public prefix,
label, dates and state only.
"""

from __future__ import annotations

from collections.abc import Iterator
from contextlib import contextmanager
from datetime import UTC, datetime, timedelta

from fastapi import APIRouter, HTTPException, status
from pydantic import BaseModel, Field

from campata.auth import (
    AuthError,
    InvalidTokenLifetimeError,
    InvalidUserNameError,
    LastAdminError,
    Role,
    TokenInfo,
    TokenNotFoundError,
    User,
    UserExistsError,
    UserNotFoundError,
)
from campata.auth.dependencies import AdminUser, AuthStoreDep, ViewerUser

router = APIRouter(prefix="/api/users", tags=["users"])

_STATUS_OF: dict[type[AuthError], int] = {
    UserExistsError: status.HTTP_409_CONFLICT,
    LastAdminError: status.HTTP_409_CONFLICT,
    UserNotFoundError: status.HTTP_404_NOT_FOUND,
    TokenNotFoundError: status.HTTP_404_NOT_FOUND,
    InvalidUserNameError: status.HTTP_422_UNPROCESSABLE_CONTENT,
    InvalidTokenLifetimeError: status.HTTP_422_UNPROCESSABLE_CONTENT,
}


@contextmanager
def _answers() -> Iterator[None]:
    """Turn the store's typed errors into HTTP answers carrying their message."""
    try:
        yield
    except AuthError as error:
        code = next((c for kind, c in _STATUS_OF.items() if isinstance(error, kind)), 400)
        raise HTTPException(code, detail=str(error)) from None


class UserCreate(BaseModel):
    name: str = Field(min_length=1, max_length=64, pattern=r"^[A-Za-z0-9._@-]+$")
    role: Role


class UserUpdate(BaseModel):
    role: Role


class UserPublic(BaseModel):
    name: str
    role: Role
    created_at: datetime

    @classmethod
    def of(cls, user: User) -> UserPublic:
        return cls(name=user.name, role=user.role, created_at=user.created_at)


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
def read_user_me(user: ViewerUser) -> UserPublic:
    """The user the request's token belongs to."""
    return UserPublic.of(user)


@router.get("", response_model=UsersPublic)
def read_users(admin: AdminUser, auth: AuthStoreDep) -> UsersPublic:
    users = [UserPublic.of(user) for user in auth.list_users()]
    return UsersPublic(data=users, count=len(users))


@router.post("", response_model=UserPublic, status_code=status.HTTP_201_CREATED)
def create_user(body: UserCreate, admin: AdminUser, auth: AuthStoreDep) -> UserPublic:
    with _answers():
        return UserPublic.of(auth.create_user(body.name, body.role))


@router.get("/{name}", response_model=UserPublic)
def read_user(name: str, admin: AdminUser, auth: AuthStoreDep) -> UserPublic:
    with _answers():
        return UserPublic.of(auth.get_user(name))


@router.patch("/{name}", response_model=UserPublic)
def update_user(name: str, body: UserUpdate, admin: AdminUser, auth: AuthStoreDep) -> UserPublic:
    with _answers():
        return UserPublic.of(auth.set_role(name, body.role))


@router.delete("/{name}", status_code=status.HTTP_204_NO_CONTENT)
def delete_user(name: str, admin: AdminUser, auth: AuthStoreDep) -> None:
    """Remove a user and every token of theirs."""
    with _answers():
        auth.delete_user(name)


@router.get("/{name}/tokens", response_model=TokensPublic)
def read_tokens(name: str, admin: AdminUser, auth: AuthStoreDep) -> TokensPublic:
    with _answers():
        tokens = [TokenPublic.of(info) for info in auth.list_tokens(name)]
    return TokensPublic(data=tokens, count=len(tokens))


@router.post("/{name}/tokens", response_model=TokenCreated, status_code=status.HTTP_201_CREATED)
def create_token(name: str, body: TokenCreate, admin: AdminUser, auth: AuthStoreDep) -> TokenCreated:
    """Issue a token for the user; the answer is the only place its secret ever appears."""
    lifetime = None if body.expires_in_days is None else timedelta(days=body.expires_in_days)
    with _answers():
        issued = auth.create_token(name, label=body.label, expires_in=lifetime)
    return TokenCreated(token=issued.token, **TokenPublic.of(issued.info).model_dump())


@router.delete("/{name}/tokens/{prefix}", response_model=TokenPublic)
def revoke_token(name: str, prefix: str, admin: AdminUser, auth: AuthStoreDep) -> TokenPublic:
    """Revoke a token at once; it stays listed, marked revoked."""
    with _answers():
        info = auth.get_token(prefix)
        if info.user_name != name:
            raise TokenNotFoundError(f"user {name!r} has no token with prefix {prefix!r}")
        return TokenPublic.of(auth.revoke_token(prefix))
