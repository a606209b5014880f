"""Behaviour specific to the remote SPARQL store: an endpoint that is down, stopped or wrong, and a
server that stops a query at its own time limit (Fuseki, configured to)."""

from __future__ import annotations

import io
import time
from pathlib import Path

import pytest

from campata.stores.graph.base import GraphStoreError, RdfFormat, ResultFormat, SparqlTimeoutError
from campata.stores.graph.remote import RemoteGraphStore
from tests.backend.fuseki import SHORT_TIMEOUT_MS, FusekiEndpoint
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


@pytest.mark.parametrize(("query", "where"), [
    # COUNT computes every row before its one solution: the server answers 503 before any solution.
    ("SELECT (COUNT(*) AS ?n) WHERE { ?a ?b ?c . ?d ?e ?f . ?g ?h ?i }", "before the answer"),
    # Solutions stream from the start: the server cuts the answer it has begun (status 200 sent).
    ("SELECT * WHERE { ?a ?b ?c . ?d ?e ?f . ?g ?h ?i }", "in the answer"),
])
def test_a_query_the_server_stops_at_its_own_time_limit_is_a_timeout(
    fuseki_graph: RemoteGraphStore, fuseki_endpoint: FusekiEndpoint, query: str, where: str
) -> None:
    # 200 triples: 200^3 = 8 million rows, far past what Fuseki does in its limit of SHORT_TIMEOUT_MS.
    fuseki_graph.replace_graph(G, io.BytesIO(b"".join(
        f'<http://example.org/s{i}> <http://example.org/p> "{i}" .\n'.encode() for i in range(200))), RdfFormat.NTRIPLES)
    short = RemoteGraphStore(fuseki_endpoint.short_time_limit_query_url, fuseki_endpoint.update_url,
                             fuseki_endpoint.store_url, timeout_s=60)
    started = time.monotonic()
    with pytest.raises(SparqlTimeoutError):
        short.query(query, ResultFormat.JSON)
    assert time.monotonic() - started < SHORT_TIMEOUT_MS / 1000 + 10, f"the server did not stop it ({where})"
    short.close()
