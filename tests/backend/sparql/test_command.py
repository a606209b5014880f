"""``campata sparql``: the answer on stdout as a table or a chosen format; errors on stderr, exit 1."""

from __future__ import annotations

import csv
import io
import json
from pathlib import Path

import pytest
import rdflib
from typer.testing import CliRunner

from campata.cli import app
from campata.config import Settings
from campata.stores.graph.embedded import EmbeddedGraphStore

from .conftest import EX, load_elements

PREFIX = f"PREFIX ex: <{EX}> PREFIX bot: <https://w3id.org/bot#>\n"
NAMES = PREFIX + "SELECT ?name ?id WHERE { ?e a bot:Element ; ex:name ?name ; ex:globalId ?id } ORDER BY ?name"


@pytest.fixture
def env(tmp_path: Path) -> dict[str, str]:
    settings = Settings(_env_file=None, data_dir=tmp_path / "data")
    settings.data_dir.mkdir()
    store = EmbeddedGraphStore(settings.graph_dir)
    load_elements(store)
    store.close()
    return {"CAMPATA_DATA_DIR": str(settings.data_dir), "CAMPATA_MODE": "local", "CAMPATA_GRAPH": "embedded"}


def test_a_select_prints_as_a_table(env):
    result = CliRunner().invoke(app, ["sparql", NAMES], env=env, terminal_width=200)
    assert result.exit_code == 0, result.output
    lines = result.stdout.splitlines()
    assert any("name" in line and "id" in line for line in lines[:3])
    assert any("Pier P2" in line and "1kTvXnbbzCWw8lcMd1dR4o" in line for line in lines)
    assert "5 rows" in result.stderr


def test_a_select_prints_in_a_chosen_format(env):
    result = CliRunner().invoke(app, ["sparql", NAMES, "--format", "csv"], env=env)
    assert result.exit_code == 0
    rows = list(csv.reader(io.StringIO(result.stdout)))
    assert rows[0] == ["name", "id"] and rows[4] == ["Pier P1", "2O2Fr$t4X7Zf8NOew3FLOH"]
    as_json = CliRunner().invoke(app, ["sparql", NAMES, "-f", "json", "--limit", "2"], env=env)
    assert len(json.loads(as_json.stdout)["results"]["bindings"]) == 2
    assert "truncated" in as_json.stderr


def test_the_query_can_come_from_a_file(env, tmp_path: Path):
    query_file = tmp_path / "ask.rq"
    query_file.write_text(PREFIX + 'ASK { ?e ex:globalId "0BTBFw6f90Nfh9rP1dlXrb" }')
    result = CliRunner().invoke(app, ["sparql", f"@{query_file}"], env=env)
    assert result.exit_code == 0
    assert result.stdout.strip() == "true"


def test_a_construct_prints_turtle(env):
    query = PREFIX + "CONSTRUCT { ?e ex:globalId ?id } WHERE { ?e ex:globalId ?id }"
    result = CliRunner().invoke(app, ["sparql", query], env=env)
    assert result.exit_code == 0
    assert len(rdflib.Graph().parse(data=result.stdout, format="turtle")) == 5


@pytest.mark.parametrize(
    ("arguments", "message"),
    [
        (["sparql", "SELECT ?x WHERE { ?x }"], "SPARQL syntax error"),
        (["sparql", PREFIX + "INSERT DATA { ex:a ex:b ex:c }"], "read-only"),
        (["sparql", NAMES, "--format", "turtle"], "not available for a SELECT query"),
        (["sparql", "@/nonexistent/query.rq"], "cannot read the query"),
    ],
)
def test_errors_go_to_stderr_with_exit_code_1(env, arguments, message):
    result = CliRunner().invoke(app, arguments, env=env)
    assert result.exit_code == 1
    assert message in result.stderr
    assert result.stdout == ""


# ---- while campata serve holds the embedded store ------------------------------------------------

from tests.backend.servers import campata_server  # noqa: E402


@pytest.fixture
def serving(env, tmp_path: Path):
    """``campata serve`` running on the data directory (it holds the embedded store), in its own
    process; yields the environment and the server."""
    with campata_server(tmp_path, env) as server:
        yield env, server


def _settings(env) -> Settings:
    return Settings(_env_file=None, data_dir=Path(env["CAMPATA_DATA_DIR"]))


def test_while_serve_holds_the_store_the_query_goes_to_the_running_platform(serving):
    from campata.auth import AuthStore

    env, server = serving
    with pytest.raises(Exception, match="already open in another process"):
        EmbeddedGraphStore(_settings(env).graph_dir)
    result = CliRunner().invoke(app, ["sparql", NAMES], env=env, terminal_width=200)
    assert result.exit_code == 0, result.output
    assert f"held by campata serve (pid {server.pid})" in result.stderr
    assert any("Pier P2" in line and "1kTvXnbbzCWw8lcMd1dR4o" in line for line in result.stdout.splitlines())
    assert "5 rows" in result.stderr
    as_csv = CliRunner().invoke(app, ["sparql", NAMES, "-f", "csv", "--limit", "2"], env=env)
    assert list(csv.reader(io.StringIO(as_csv.stdout)))[4] == ["Pier P1", "2O2Fr$t4X7Zf8NOew3FLOH"]
    assert "put a LIMIT in the query" in as_csv.stderr
    # The token issued for each query was revoked after it.
    store = AuthStore.open(_settings(env))
    try:
        issued = [t for t in store.list_tokens("admin") if "campata sparql" in t.label]
        assert len(issued) == 2 and all(t.revoked_at is not None for t in issued)
    finally:
        store.close()


def test_a_syntax_error_from_the_running_platform_is_reported_on_stderr(serving):
    env, _ = serving
    result = CliRunner().invoke(app, ["sparql", "SELECT ?x WHERE { ?x ?y }"], env=env)
    assert result.exit_code == 1 and "SPARQL syntax error" in result.stderr and "HTTP 400" in result.stderr


def test_a_token_given_is_used_and_a_bad_one_is_refused(serving):
    from campata.auth.testing import create_user_with_token

    env, _ = serving
    _, admin = create_user_with_token(_settings(env), "ada", "admin")  # the graphs belong to no scene
    result = CliRunner().invoke(app, ["sparql", NAMES, "--token", admin], env=env)
    assert result.exit_code == 0 and "5 rows" in result.stderr
    bad = CliRunner().invoke(app, ["sparql", NAMES], env={**env, "CAMPATA_TOKEN": "cmp_not-a-token"})
    assert bad.exit_code == 1 and "HTTP 401" in bad.stderr


def test_without_a_running_serve_a_locked_store_is_explained(env):
    holder = EmbeddedGraphStore(_settings(env).graph_dir)  # this process holds it, no serve recorded
    try:
        result = CliRunner().invoke(app, ["sparql", NAMES], env=env)
    finally:
        holder.close()
    assert result.exit_code == 1 and "no running campata serve recorded its address" in result.stderr
