"""``campata users ...`` and ``campata tokens ...``: manage accounts and API tokens from the shell.

They work on the platform's index database directly (``CAMPATA_DATA_DIR``), so they run beside a
live server or before its first start. A token's secret is printed once, when it is created.
"""

from __future__ import annotations

from collections.abc import Iterator
from contextlib import contextmanager
from datetime import UTC, datetime, timedelta
from typing import Annotated

import typer

from campata.auth import AuthError, AuthStore, Role, TokenInfo, UnknownRoleError
from campata.config import InsecureSettingsError, Settings, check_secrets

users_app = typer.Typer(help="Manage users (roles: viewer < inspector < manager < admin).", no_args_is_help=True)
tokens_app = typer.Typer(help="Issue, list and revoke API tokens.", no_args_is_help=True)


@contextmanager
def _auth_store() -> Iterator[AuthStore]:
    """The store of the configured platform; any user or token error ends the command with exit 1."""
    try:
        settings = Settings()
        check_secrets(settings)
        store = AuthStore.open(settings)
    except InsecureSettingsError as error:
        typer.echo(f"error: {error}", err=True)
        raise typer.Exit(1) from None
    try:
        yield store
    except (AuthError, UnknownRoleError) as error:
        typer.echo(f"error: {error}", err=True)
        raise typer.Exit(1) from None
    finally:
        store.close()


def _when(moment: datetime | None, never: str = "-") -> str:
    return never if moment is None else moment.astimezone(UTC).strftime("%Y-%m-%d %H:%M UTC")


def _state(info: TokenInfo) -> str:
    if info.revoked_at is not None:
        return "revoked"
    if info.expires_at is not None and datetime.now(UTC) >= info.expires_at:
        return "expired"
    return "active"


@users_app.command("add")
def users_add(
    name: str,
    role: Annotated[str, typer.Option(help="viewer, inspector, manager or admin")] = "viewer",
) -> None:
    """Create a user with a role."""
    with _auth_store() as store:
        user = store.create_user(name, Role.parse(role))
    typer.echo(f"Added user {user.name} with role {user.role.value}.")
    typer.echo(f"Issue a token with: campata tokens create {user.name}")


@users_app.command("list")
def users_list() -> None:
    """List users and their roles."""
    with _auth_store() as store:
        users = store.list_users()
        counts = {user.name: 0 for user in users}
        for info in store.list_tokens():
            if _state(info) == "active":
                counts[info.user_name] += 1
    if not users:
        typer.echo("No users yet.")
        return
    typer.echo(f"{'NAME':<32} {'ROLE':<10} {'ACTIVE TOKENS':>13}  CREATED")
    for user in users:
        typer.echo(f"{user.name:<32} {user.role.value:<10} {counts[user.name]:>13}  {_when(user.created_at)}")


@users_app.command("set-role")
def users_set_role(name: str, role: str) -> None:
    """Change a user's role."""
    with _auth_store() as store:
        user = store.set_role(name, Role.parse(role))
    typer.echo(f"User {user.name} now has role {user.role.value}.")


@users_app.command("remove")
def users_remove(name: str) -> None:
    """Remove a user and all their tokens."""
    with _auth_store() as store:
        store.delete_user(name)
    typer.echo(f"Removed user {name} and their tokens.")


@tokens_app.command("create")
def tokens_create(
    user: str,
    expires_days: Annotated[
        float | None, typer.Option("--expires-days", min=0.0, help="Lifetime in days (default: until revoked)")
    ] = None,
    label: Annotated[str, typer.Option(help="What the token is for")] = "",
) -> None:
    """Issue an API token for a user and print it once."""
    lifetime = None if expires_days is None else timedelta(days=expires_days)
    with _auth_store() as store:
        issued = store.create_token(user, label=label, expires_in=lifetime)
    info = issued.info
    typer.echo(
        f"Created token {info.prefix} for {info.user_name}, "
        f"{'valid until revoked' if info.expires_at is None else 'expires ' + _when(info.expires_at)}."
    )
    typer.echo("Store it now; it is not shown again:")
    typer.echo(issued.token)


@tokens_app.command("list")
def tokens_list(user: Annotated[str | None, typer.Argument(help="Only this user's tokens")] = None) -> None:
    """List tokens (prefix, owner, state; never the secret)."""
    with _auth_store() as store:
        tokens = store.list_tokens(user)
    if not tokens:
        typer.echo("No tokens.")
        return
    typer.echo(f"{'PREFIX':<13} {'USER':<24} {'STATE':<8} {'EXPIRES':<21} {'LAST USED':<21} LABEL")
    for info in tokens:
        typer.echo(
            f"{info.prefix:<13} {info.user_name:<24} {_state(info):<8} {_when(info.expires_at, 'never'):<21} "
            f"{_when(info.last_used_at):<21} {info.label}"
        )


@tokens_app.command("revoke")
def tokens_revoke(prefix: str) -> None:
    """Revoke a token by its prefix (the 12 characters after ``cmp_``); it stops working at once."""
    with _auth_store() as store:
        info = store.revoke_token(prefix)
    typer.echo(f"Revoked token {info.prefix} of {info.user_name}.")


def register(app: typer.Typer) -> None:
    app.add_typer(users_app, name="users")
    app.add_typer(tokens_app, name="tokens")
