"""The sparql service as its container runs it: ``create_app`` with ``CAMPATA_SERVICES=sparql``."""

from __future__ import annotations

from pathlib import Path

from fastapi.testclient import TestClient

from campata.auth import Role
from campata.auth.testing import bearer, create_user_with_token
from campata.config import Settings
from campata.main import create_app
from campata.stores.graph.embedded import EmbeddedGraphStore

from .conftest import EX, load_elements


def test_the_sparql_service_answers_queries_over_the_platform_store(tmp_path: Path):
    settings = Settings(_env_file=None, data_dir=tmp_path / "data", services="sparql", secret_key="service-test")
    settings.data_dir.mkdir()
    store = EmbeddedGraphStore(settings.graph_dir)
    load_elements(store)
    store.close()
    _, token = create_user_with_token(settings, "reader", Role.ADMIN)  # the graphs belong to no scene

    with TestClient(create_app(settings)) as client:
        query = f'PREFIX ex: <{EX}> SELECT ?name WHERE {{ ?e ex:globalId "0BTBFw6f90Nfh9rP1dlXrb" ; ex:name ?name }}'
        answer = client.get("/sparql", params={"query": query}, headers=bearer(token))
        assert answer.status_code == 200, answer.text
        assert answer.json()["results"]["bindings"][0]["name"]["value"] == 'Bearing B1, "east"'
        # Only the sparql router (and health) is mounted in this service.
        assert client.get("/api/scenes", headers=bearer(token)).status_code == 404
        assert "/sparql" in client.get("/api/openapi.json").json()["paths"]
