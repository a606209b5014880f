"""Fixtures for the SPARQL endpoint tests: a small element graph in a fresh store (embedded and
remote, through the shared ``graph_store`` fixture) and an app serving ``/sparql`` over it."""

from __future__ import annotations

import io
import threading
import time
from collections.abc import Iterator
from dataclasses import dataclass
from pathlib import Path
from types import SimpleNamespace

import pytest
import uvicorn
from fastapi import FastAPI
from fastapi.testclient import TestClient

from campata.api.errors import install_error_handlers
from campata.api.routes import sparql
from campata.auth import Role
from campata.auth.testing import bearer, create_user_with_token
from campata.config import Settings
from campata.stores.graph.base import GraphStore, RdfFormat

from tests.backend.servers import free_port

EX = "http://example.org/campata-test/"
MODEL_A = EX + "graph/model-a"
MODEL_B = EX + "graph/model-b"

# Two models; five elements in all. Expected answers in the tests are read off this text by hand.
MODEL_A_TTL = f"""
@prefix ex: <{EX}> .
@prefix bot: <https://w3id.org/bot#> .
@prefix ifc: <https://standards.buildingsmart.org/IFC/DEV/IFC4_3/OWL#> .
@prefix xsd: <http://www.w3.org/2001/XMLSchema#> .

ex:pier1 a bot:Element, ifc:IfcPier ; ex:globalId "2O2Fr$t4X7Zf8NOew3FLOH" ; ex:name "Pier P1" ; ex:height_m "7.5"^^xsd:decimal .
ex:pier2 a bot:Element, ifc:IfcPier ; ex:globalId "1kTvXnbbzCWw8lcMd1dR4o" ; ex:name "Pier P2" ; ex:height_m "8.25"^^xsd:decimal .
ex:deck1 a bot:Element, ifc:IfcSlab ; ex:globalId "3cUkl32yn9qRSPvBJVyWYp" ; ex:name "Deck span 1"@en .
"""
MODEL_B_TTL = f"""
@prefix ex: <{EX}> .
@prefix bot: <https://w3id.org/bot#> .
@prefix ifc: <https://standards.buildingsmart.org/IFC/DEV/IFC4_3/OWL#> .

ex:bearing1 a bot:Element, ifc:IfcBearing ; ex:globalId "0BTBFw6f90Nfh9rP1dlXrb" ; ex:name "Bearing B1, \\"east\\"" .
ex:abutment1 a bot:Element, ifc:IfcWall ; ex:globalId "1hqIFTRjfV6AWq_bMtnZwI" ; ex:name "Abutment A1" .
"""
TRIPLES_A = 3 * 4 + 2  # 3 elements x (2 types + globalId + name) + 2 heights
TRIPLES_B = 2 * 4


def load_elements(store: GraphStore) -> None:
    store.replace_graph(MODEL_A, io.BytesIO(MODEL_A_TTL.encode()), RdfFormat.TURTLE)
    store.replace_graph(MODEL_B, io.BytesIO(MODEL_B_TTL.encode()), RdfFormat.TURTLE)


@dataclass
class Endpoint:
    client: TestClient
    settings: Settings
    store: GraphStore
    headers: dict[str, str]
    """Authorization for a platform admin, who queries every graph of the store (the test graphs
    belong to no scene; what a member of an organisation reads is tested in tests/backend/auth)."""


def make_app(settings: Settings, store: GraphStore) -> FastAPI:
    """The /sparql router alone, over ``store``, as ``create_app`` would mount it."""
    app = FastAPI()
    app.state.settings = settings
    app.state.platform = SimpleNamespace(settings=settings, graph=store, auth=None)
    install_error_handlers(app)
    app.include_router(sparql.router)
    return app


@pytest.fixture
def sparql_settings(tmp_path: Path) -> Settings:
    return Settings(
        _env_file=None,
        data_dir=tmp_path / "data",
        secret_key="sparql-tests-server-secret",
        sparql_timeout_s=10.0,
        sparql_result_limit=1000,
    )


@pytest.fixture
def endpoint(graph_store: GraphStore, sparql_settings: Settings) -> Iterator[Endpoint]:
    load_elements(graph_store)
    _, token = create_user_with_token(sparql_settings, "reader", Role.ADMIN)
    app = make_app(sparql_settings, graph_store)
    with TestClient(app) as client:
        yield Endpoint(client, sparql_settings, graph_store, bearer(token))
    if hasattr(app.state, "auth_store"):  # opened by the first authenticated request
        app.state.auth_store.close()


@dataclass
class LiveEndpoint:
    url: str
    token: str
    store: GraphStore


@pytest.fixture
def live_endpoint(graph_store: GraphStore, sparql_settings: Settings) -> Iterator[LiveEndpoint]:
    """/sparql served by a real uvicorn on a free loopback port, stopped after the test."""
    load_elements(graph_store)
    _, token = create_user_with_token(sparql_settings, "reader", Role.ADMIN)
    app = make_app(sparql_settings, graph_store)
    port = free_port()
    server = uvicorn.Server(uvicorn.Config(app, host="127.0.0.1", port=port, log_level="warning", lifespan="off"))
    thread = threading.Thread(target=server.run, name="uvicorn-sparql", daemon=True)
    thread.start()
    deadline = time.monotonic() + 20
    while not server.started:
        if not thread.is_alive() or time.monotonic() > deadline:
            raise RuntimeError("uvicorn did not start")
        time.sleep(0.02)
    try:
        yield LiveEndpoint(f"http://127.0.0.1:{port}/sparql", token, graph_store)
    finally:
        server.should_exit = True
        thread.join(timeout=20)
        if hasattr(app.state, "auth_store"):
            app.state.auth_store.close()

