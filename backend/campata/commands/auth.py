"""``campata users ...``, ``campata orgs ...`` and ``campata tokens ...``: manage accounts,
organisations and API tokens from the shell.

They work on the platform's index database directly (``CAMPATA_DATA_DIR``), so they run beside a
live server or before its first start. A token's secret is printed once, when it is created.
"""

from __future__ import annotations

from collections.abc import Iterator
from contextlib import contextmanager
from datetime import UTC, datetime, timedelta
from typing import Annotated

import typer

from campata.auth import DEFAULT_ORGANISATION, AuthError, AuthStore, Role, TokenInfo, UnknownRoleError, User
from campata.config import InsecureSettingsError, Settings, check_secrets

users_app = typer.Typer(help="Manage users: a role (viewer < inspector < manager) in each of their organisations, "
                        "or admin of the whole platform.", no_args_is_help=True)
orgs_app = typer.Typer(help="Manage organisations and their members.", no_args_is_help=True)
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


_ORGANISATION_OPTION = typer.Option("--organisation", "-o", help="The organisation the role is held in")


def _roles(user: User) -> str:
    """``admin`` for a platform admin, else ``org:role`` for each membership."""
    parts = ["admin"] if user.platform_admin else []
    parts += [f"{m.organisation}:{m.role.value}" for m in user.memberships]
    return ", ".join(parts) or "-"


def _read_new_password(name: str) -> str:
    return typer.prompt(f"New password for {name}", hide_input=True, confirmation_prompt=True)


@users_app.command("add")
def users_add(
    name: str,
    role: Annotated[str, typer.Option(help="viewer, inspector or manager in the organisation; admin: platform admin")] = "viewer",
    organisation: Annotated[str, _ORGANISATION_OPTION] = DEFAULT_ORGANISATION,
    password: Annotated[bool, typer.Option("--password", help="Ask for a password to sign in on the pages")] = False,
) -> None:
    """Create a user with a role in an organisation (or a platform admin)."""
    with _auth_store() as store:
        user = store.create_user(name, Role.parse(role), organisation)
        if password:
            store.set_password(name, _read_new_password(name))
    typer.echo(f"Added user {user.name}: {_roles(user)}.")
    typer.echo(f"Issue a token with: campata tokens create {user.name}")


@users_app.command("list")
def users_list(
    organisation: Annotated[str | None, typer.Option("--organisation", "-o", help="Only this organisation's members")] = None,
) -> None:
    """List users, their organisations and roles."""
    with _auth_store() as store:
        users = store.list_users(organisation)
        counts = {user.name: 0 for user in users}
        for info in store.list_tokens():
            if _state(info) == "active" and info.user_name in counts:
                counts[info.user_name] += 1
    if not users:
        typer.echo("No users yet.")
        return
    typer.echo(f"{'NAME':<32} {'ROLES':<40} {'PASSWORD':<8} {'ACTIVE TOKENS':>13}  CREATED")
    for user in users:
        typer.echo(f"{user.name:<32} {_roles(user):<40} {'yes' if user.has_password else 'no':<8} "
                   f"{counts[user.name]:>13}  {_when(user.created_at)}")


@users_app.command("set-role")
def users_set_role(name: str, role: str, organisation: Annotated[str, _ORGANISATION_OPTION] = DEFAULT_ORGANISATION) -> None:
    """Set a user's role in an organisation (admin: make them a platform admin)."""
    with _auth_store() as store:
        user = store.set_role(name, Role.parse(role), organisation)
    typer.echo(f"User {user.name} now has: {_roles(user)}.")


@users_app.command("passwd")
def users_passwd(
    name: str,
    password_stdin: Annotated[bool, typer.Option("--password-stdin", help="Read the password from the first line of standard input (scripts)")] = False,
) -> None:
    """Set (or reset) a user's password; they are signed out of every browser."""
    import sys

    with _auth_store() as store:
        store.get_user(name)
        password = sys.stdin.readline().rstrip("\r\n") if password_stdin else _read_new_password(name)
        store.set_password(name, password)
    typer.echo(f"Password of {name} set; their browser sessions have ended.")


@users_app.command("remove")
def users_remove(name: str) -> None:
    """Remove a user and all their tokens."""
    with _auth_store() as store:
        store.delete_user(name)
    typer.echo(f"Removed user {name} and their tokens.")


@orgs_app.command("add")
def orgs_add(organisation: str, title: Annotated[str, typer.Option(help="The name people read")]) -> None:
    """Create an organisation (its id: lower-case letters, digits and hyphens)."""
    with _auth_store() as store:
        created = store.create_organisation(organisation, title)
    typer.echo(f"Added organisation {created.id} ({created.title}).")
    typer.echo(f"Add members with: campata orgs add-member {created.id} USER --role inspector")


@orgs_app.command("list")
def orgs_list() -> None:
    """List organisations with their member counts."""
    with _auth_store() as store:
        rows = [(o, len(store.organisation_members(o.id))) for o in store.list_organisations()]
    typer.echo(f"{'ID':<32} {'MEMBERS':>7}  TITLE")
    for organisation, members in rows:
        typer.echo(f"{organisation.id:<32} {members:>7}  {organisation.title}")


@orgs_app.command("rename")
def orgs_rename(organisation: str, title: str) -> None:
    """Change the title of an organisation (its id stays)."""
    with _auth_store() as store:
        store.rename_organisation(organisation, title)
    typer.echo(f"Organisation {organisation} is now titled {title!r}.")


@orgs_app.command("add-member")
def orgs_add_member(organisation: str, name: str,
                    role: Annotated[str, typer.Option(help="viewer, inspector or manager")] = "viewer") -> None:
    """Make a user a member of an organisation with a role (or change their role there)."""
    with _auth_store() as store:
        user = store.set_membership(name, organisation, Role.parse(role))
    typer.echo(f"User {user.name} now has: {_roles(user)}.")


@orgs_app.command("remove-member")
def orgs_remove_member(organisation: str, name: str) -> None:
    """Take a user out of an organisation."""
    with _auth_store() as store:
        user = store.remove_membership(name, organisation)
    typer.echo(f"User {user.name} now has: {_roles(user)}.")


@orgs_app.command("remove")
def orgs_remove(organisation: str) -> None:
    """Remove an organisation that holds no scene (its members stay users)."""
    from campata.index import open_index

    with _auth_store() as store:
        index = open_index(store.path)
        try:
            scenes = index.scene_count(organisation)
        finally:
            index.close()
        store.delete_organisation(organisation, scene_count=scenes)
    typer.echo(f"Removed organisation {organisation}.")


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
    app.add_typer(orgs_app, name="orgs")
    app.add_typer(tokens_app, name="tokens")
