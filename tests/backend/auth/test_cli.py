"""``campata users`` and ``campata tokens``: each prints what it did; errors go to stderr, exit 1."""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import pytest
from typer.testing import CliRunner

from campata.auth import AuthStore, InvalidTokenError, Role
from campata.cli import app
from campata.config import DEFAULT_SECRET, Settings


@pytest.fixture
def env(settings: Settings) -> dict[str, str]:
    return {
        "CAMPATA_DATA_DIR": str(settings.data_dir),
        "CAMPATA_SECRET_KEY": settings.secret_key,
        "CAMPATA_MODE": "local",
    }


@pytest.fixture
def runner() -> CliRunner:
    return CliRunner()


def test_users_add_and_list(runner: CliRunner, env, settings: Settings):
    added = runner.invoke(app, ["users", "add", "ada", "--role", "inspector"], env=env)
    assert added.exit_code == 0, added.output
    assert "Added user ada: default:inspector." in added.stdout
    listed = runner.invoke(app, ["users", "list"], env=env)
    assert listed.exit_code == 0
    assert "ada" in listed.stdout and "inspector" in listed.stdout
    store = AuthStore.open(settings)
    assert store.get_user("ada").role is Role.INSPECTOR
    store.close()


def test_tokens_create_prints_a_working_token_once(runner: CliRunner, env, settings: Settings):
    runner.invoke(app, ["users", "add", "ada", "--role", "manager"], env=env)
    created = runner.invoke(app, ["tokens", "create", "ada", "--expires-days", "7", "--label", "laptop"], env=env)
    assert created.exit_code == 0, created.output
    token = created.stdout.strip().splitlines()[-1]
    assert "expires" in created.stdout
    store = AuthStore.open(settings)
    assert store.authenticate(token).name == "ada"
    store.close()

    listed = runner.invoke(app, ["tokens", "list", "ada"], env=env)
    assert listed.exit_code == 0
    assert token[4:16] in listed.stdout and "laptop" in listed.stdout and "active" in listed.stdout
    assert token not in listed.stdout


def test_no_token_prefix_reads_as_an_option():
    # One in 64 prefixes began with "-": `campata tokens revoke PREFIX` then took it for an option.
    from campata.auth.tokens import new_token, parse_token

    assert not [p for p in (parse_token(new_token()) for _ in range(2000)) if p is None or p.startswith("-")]


def test_tokens_revoke_stops_the_token(runner: CliRunner, env, settings: Settings):
    runner.invoke(app, ["users", "add", "ada"], env=env)
    token = runner.invoke(app, ["tokens", "create", "ada"], env=env).stdout.strip().splitlines()[-1]
    revoked = runner.invoke(app, ["tokens", "revoke", token[4:16]], env=env)
    assert revoked.exit_code == 0
    assert f"Revoked token {token[4:16]} of ada." in revoked.stdout
    store = AuthStore.open(settings)
    with pytest.raises(InvalidTokenError):
        store.authenticate(token)
    store.close()
    assert "revoked" in runner.invoke(app, ["tokens", "list"], env=env).stdout


@pytest.mark.parametrize(
    ("arguments", "message"),
    [
        (["users", "add", "ada", "--role", "owner"], "unknown role 'owner'"),
        (["tokens", "create", "nobody"], "no user named 'nobody'"),
        (["tokens", "revoke", "nosuchprefix"], "no token with prefix 'nosuchprefix'"),
        (["users", "remove", "nobody"], "no user named 'nobody'"),
        (["users", "add", "bad name"], "user name 'bad name'"),
    ],
)
def test_errors_go_to_stderr_with_exit_code_1(runner: CliRunner, env, arguments, message):
    result = runner.invoke(app, arguments, env=env)
    assert result.exit_code == 1
    assert message in result.stderr
    assert result.stdout == ""


def test_adding_a_user_twice_fails(runner: CliRunner, env):
    assert runner.invoke(app, ["users", "add", "ada"], env=env).exit_code == 0
    again = runner.invoke(app, ["users", "add", "ada"], env=env)
    assert again.exit_code == 1 and "already exists" in again.stderr


def test_the_commands_refuse_default_secrets_in_production(runner: CliRunner, settings: Settings):
    env = {
        "CAMPATA_DATA_DIR": str(settings.data_dir),
        "CAMPATA_MODE": "production",
        "CAMPATA_SECRET_KEY": DEFAULT_SECRET,
    }
    result = runner.invoke(app, ["users", "list"], env=env)
    assert result.exit_code == 1
    assert "CAMPATA_SECRET_KEY" in result.stderr


def test_the_installed_command_runs_as_a_process(env, tmp_path: Path):
    campata = Path(sys.executable).with_name("campata")
    completed = subprocess.run(
        [str(campata), "users", "add", "grace", "--role", "admin"],
        env={**os.environ, **env},
        capture_output=True,
        text=True,
        timeout=60,
        cwd=tmp_path,
    )
    assert completed.returncode == 0, completed.stderr
    assert "Added user grace: admin." in completed.stdout
    failed = subprocess.run(
        [str(campata), "tokens", "create", "nobody"],
        env={**os.environ, **env},
        capture_output=True,
        text=True,
        timeout=60,
        cwd=tmp_path,
    )
    assert failed.returncode == 1
    assert "error: no user named 'nobody'" in failed.stderr


def test_organisations_members_and_passwords_from_the_shell(runner: CliRunner, env, settings: Settings):
    assert runner.invoke(app, ["orgs", "add", "anas", "--title", "ANAS S.p.A."], env=env).exit_code == 0
    added = runner.invoke(app, ["users", "add", "ines", "--role", "inspector", "-o", "anas"], env=env)
    assert added.exit_code == 0 and "anas:inspector" in added.stdout
    assert runner.invoke(app, ["orgs", "add-member", "anas", "ada", "--role", "viewer"], env=env).exit_code == 1
    member = runner.invoke(app, ["orgs", "add-member", "default", "ines", "--role", "viewer"], env=env)
    assert "anas:inspector, default:viewer" in member.stdout
    listed = runner.invoke(app, ["orgs", "list"], env=env).stdout
    assert "anas" in listed and "ANAS S.p.A." in listed
    weak = runner.invoke(app, ["users", "passwd", "ines", "--password-stdin"], input="short\n", env=env)
    assert weak.exit_code == 1 and "12 characters" in weak.output
    done = runner.invoke(app, ["users", "passwd", "ines", "--password-stdin"], input="a long enough passphrase\n", env=env)
    assert done.exit_code == 0, done.output
    assert "a long enough passphrase" not in done.output
    store = AuthStore.open(settings)
    import logging

    assert store.sign_in("ines", "a long enough passphrase", "cli-test", logging.getLogger("test")).user.name == "ines"
    store.close()
    assert runner.invoke(app, ["orgs", "remove", "default"], env=env).exit_code == 1
    assert runner.invoke(app, ["orgs", "remove-member", "anas", "ines"], env=env).exit_code == 0
    assert runner.invoke(app, ["orgs", "remove", "anas"], env=env).exit_code == 0


from tests.backend.services.helpers import viaduct_ifc  # noqa: E402,F401 - fixture


def test_an_import_goes_to_the_scene_of_the_organisation_named(runner: CliRunner, env, settings: Settings,
                                                               viaduct_ifc):  # noqa: F811 - the fixture
    unknown = runner.invoke(app, ["import-ifc", str(viaduct_ifc), "--scene", "Ponte", "-o", "no-such-org"],
                            env={**env, "CAMPATA_JOBS_ISOLATED": "false"})
    assert unknown.exit_code == 1 and "no organisation 'no-such-org'" in unknown.output
    assert runner.invoke(app, ["orgs", "add", "anas", "--title", "ANAS S.p.A."], env=env).exit_code == 0
    imported = runner.invoke(app, ["import-ifc", str(viaduct_ifc), "--scene", "Ponte", "-o", "anas"],
                             env={**env, "CAMPATA_JOBS_ISOLATED": "false"})
    assert imported.exit_code == 0, imported.output
    from campata.index import open_index

    index = open_index(settings.index_path)
    try:
        (scene,) = index.list_scenes()
        assert (scene.name, scene.organisation, scene.model_count) == ("Ponte", "anas", 1)
    finally:
        index.close()
