"""Behaviour specific to the remote SPARQL store: an endpoint that is down, stopped or wrong."""

from __future__ import annotations

import io
from pathlib import Path

import pytest

from campata.stores.graph.base import GraphStoreError, RdfFormat, ResultFormat
from campata.stores.graph.remote import RemoteGraphStore
from tests.backend.servers import OxigraphEndpoint, free_port, oxigraph_server

G = "https://campata.example/graph/model/1"
TRIPLE = b'<http://example.org/a> <http://example.org/p> "1" .\n'


def every_operation(store: RemoteGraphStore) -> list:
    return [
        lambda: store.query("SELECT * WHERE { ?s ?p ?o }", ResultFormat.JSON),
        lambda: store.select("SELECT * WHERE { ?s ?p ?o }"),
        lambda: store.ask("ASK { ?s ?p ?o }"),
        lambda: store.update("CLEAR ALL"),
        lambda: store.replace_graph(G, io.BytesIO(TRIPLE), RdfFormat.NTRIPLES),
        lambda: store.drop_graph(G),
        lambda: store.named_graphs(),
        lambda: store.triple_count(),
        lambda: store.ping(),
    ]


def test_an_endpoint_nobody_listens_on_raises_graph_store_error() -> None:
    base = f"http://127.0.0.1:{free_port()}"
    store = RemoteGraphStore(f"{base}/query", f"{base}/update", f"{base}/store", timeout_s=5)
    for operation in every_operation(store):
        with pytest.raises(GraphStoreError, match="unreachable"):
            operation()


def test_a_server_that_stops_turns_every_call_into_graph_store_error(tmp_path: Path) -> None:
    with oxigraph_server(tmp_path) as endpoint:
        store = RemoteGraphStore(*endpoint, timeout_s=5)
        store.replace_graph(G, io.BytesIO(TRIPLE), RdfFormat.NTRIPLES)
        assert store.triple_count(G) == 1
    for operation in every_operation(store):
        with pytest.raises(GraphStoreError):
            operation()


def test_a_wrong_endpoint_path_is_a_graph_store_error_not_a_syntax_error(oxigraph_endpoint: OxigraphEndpoint) -> None:
    base = oxigraph_endpoint.query_url.rsplit("/", 1)[0]
    store = RemoteGraphStore(f"{base}/nothing-here", f"{base}/nothing-here", f"{base}/nothing-here", timeout_s=5)
    with pytest.raises(GraphStoreError, match="404"):
        store.select("SELECT * WHERE { ?s ?p ?o }")
    with pytest.raises(GraphStoreError, match="404"):
        store.update("CLEAR ALL")


def test_graphs_written_through_one_client_are_seen_by_another(remote_graph: RemoteGraphStore, oxigraph_endpoint: OxigraphEndpoint) -> None:
    remote_graph.replace_graph(G, io.BytesIO(TRIPLE), RdfFormat.NTRIPLES)
    other = RemoteGraphStore(*oxigraph_endpoint)
    assert other.named_graphs() == [G]
    other.close()
