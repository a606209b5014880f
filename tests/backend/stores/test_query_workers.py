"""Query workers (campata.stores.graph.query_workers) over both stores: answers as the store's own
query() gives them, a query past its time or memory limit stopped with its process, snapshots of
the embedded store that follow its writes."""

from __future__ import annotations

import io
import os
import threading
from collections.abc import Iterator
from pathlib import Path

import pytest

from campata.stores.graph.base import GraphStore, RdfFormat, ResultFormat, SparqlSyntaxError, SparqlTimeoutError
from campata.stores.graph.embedded import EmbeddedGraphStore
from campata.stores.graph.query_workers import QueryCall, QueryMemoryError, QueryWorkers
from campata.stores.graph.remote import RemoteGraphStore

from tests.backend.servers import OxigraphEndpoint, oxigraph_server

G = "http://example.org/query-workers/g"
H = "http://example.org/query-workers/h"
CROSS_COUNT = "SELECT (COUNT(*) AS ?n) WHERE { ?a ?b ?c . ?d ?e ?f . ?g ?h ?i }"
"""No first solution before 10^12 combinations over the 10,000 triples of :func:`_load`."""


@pytest.fixture(scope="module")
def workers() -> Iterator[QueryWorkers]:
    pool = QueryWorkers(2)
    yield pool
    pool.close()


@pytest.fixture(scope="module")
def own_oxigraph(tmp_path_factory: pytest.TempPathFactory) -> Iterator[OxigraphEndpoint]:
    """An Oxigraph server of this module's: it goes on evaluating the queries whose connection the
    workers close (oxigraph issue #1874), until it is stopped after the module."""
    with oxigraph_server(tmp_path_factory.mktemp("own-oxigraph")) as endpoint:
        yield endpoint


@pytest.fixture
def remote_graph(own_oxigraph: OxigraphEndpoint) -> Iterator[RemoteGraphStore]:
    store = RemoteGraphStore(*own_oxigraph, timeout_s=30.0)
    store.update("DROP SILENT ALL")
    yield store
    store.close()


@pytest.fixture
def disk_graph(tmp_path: Path) -> Iterator[EmbeddedGraphStore]:
    store = EmbeddedGraphStore(tmp_path / "graph")
    yield store
    store.close()


@pytest.fixture(params=["disk", "memory", "remote"])
def any_graph(request: pytest.FixtureRequest) -> GraphStore:
    return request.getfixturevalue({"disk": "disk_graph", "memory": "embedded_graph", "remote": "remote_graph"}[request.param])


def _ntriples(n: int, graph_tag: str = "") -> bytes:
    return "".join(f'<urn:x-test:s{i}> <urn:x-test:p{i % 7}> "{graph_tag}{i}" .\n' for i in range(n)).encode()


def _load(store: GraphStore, n: int = 10_000) -> None:
    store.replace_graph(G, io.BytesIO(_ntriples(n)), RdfFormat.NTRIPLES)


def _run(workers: QueryWorkers, store: GraphStore, text: str, timeout_s: float = 30.0, memory_limit_mb: int = 256,
         **call: object):
    with store.worker_reader() as reader:
        return workers.run(reader, QueryCall(text, call.pop("result_format", ResultFormat.JSON), **call),  # type: ignore[arg-type]
                           timeout_s=timeout_s, memory_limit_mb=memory_limit_mb)


def _alive(pid: int) -> bool:
    try:
        state = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()[0]
    except OSError:
        return False
    return state != "Z"


def test_a_worker_answers_as_the_store_itself_does(workers: QueryWorkers, any_graph: GraphStore) -> None:
    _load(any_graph, 50)
    text = f"SELECT ?s ?o WHERE {{ GRAPH <{G}> {{ ?s ?p ?o }} }} ORDER BY ?o"
    for result_format in (ResultFormat.JSON, ResultFormat.CSV):
        mine = _run(workers, any_graph, text, result_format=result_format, limit=20)
        assert mine == any_graph.query(text, result_format, limit=20)
        assert mine.truncated
    construct = f"CONSTRUCT {{ ?s ?p ?o }} WHERE {{ GRAPH <{G}> {{ ?s ?p ?o }} }}"
    assert (_run(workers, any_graph, construct, result_format=ResultFormat.NTRIPLES).body.count(b"\n")
            == any_graph.query(construct, ResultFormat.NTRIPLES).body.count(b"\n") == 50)


def test_a_bad_query_comes_back_as_its_error_and_leaves_the_worker_in_place(
        workers: QueryWorkers, disk_graph: EmbeddedGraphStore) -> None:
    _load(disk_graph, 5)
    _run(workers, disk_graph, "ASK {}")
    before = set(workers.pids())
    with pytest.raises(SparqlSyntaxError):
        _run(workers, disk_graph, "SELECT * WHERE { ?s ?p }")
    assert set(workers.pids()) == before


def test_a_query_past_its_time_limit_is_stopped_with_its_worker(workers: QueryWorkers, any_graph: GraphStore) -> None:
    _load(any_graph)
    _run(workers, any_graph, "ASK {}")
    before = set(workers.pids())
    with pytest.raises(SparqlTimeoutError):
        _run(workers, any_graph, CROSS_COUNT, timeout_s=1.0)
    gone = before - set(workers.pids())
    assert len(gone) == 1 and not any(_alive(pid) for pid in gone)
    assert _run(workers, any_graph, "ASK {}").body.endswith(b"true}")


def test_a_query_past_its_memory_limit_is_stopped_and_the_next_one_answered(
        workers: QueryWorkers, disk_graph: EmbeddedGraphStore) -> None:
    _load(disk_graph)
    with pytest.raises(QueryMemoryError, match="memory limit of 64 MB"):
        _run(workers, disk_graph, "SELECT * WHERE { ?a ?b ?c . ?d ?e ?f } ORDER BY ?c ?f", memory_limit_mb=64)
    assert _run(workers, disk_graph, f"ASK {{ GRAPH <{G}> {{ ?s ?p ?o }} }}").body.endswith(b"true}")


def test_every_worker_busy_until_the_deadline_is_a_timeout(workers: QueryWorkers, disk_graph: EmbeddedGraphStore) -> None:
    _load(disk_graph)
    errors: list[BaseException] = []

    def overrun() -> None:
        try:
            _run(workers, disk_graph, CROSS_COUNT, timeout_s=3.0)
        except BaseException as error:  # noqa: BLE001 - looked at below
            errors.append(error)

    hogs = [threading.Thread(target=overrun) for _ in range(workers.size)]
    for hog in hogs:
        hog.start()
    while len(workers._busy) < workers.size:  # both workers taken
        threading.Event().wait(0.02)
    with pytest.raises(SparqlTimeoutError, match="waiting for a free query worker"):
        _run(workers, disk_graph, "ASK {}", timeout_s=0.5)
    for hog in hogs:
        hog.join()
    assert len(errors) == workers.size and all(isinstance(e, SparqlTimeoutError) for e in errors)


def test_a_worker_sees_every_write_that_finished_before_its_query(
        workers: QueryWorkers, disk_graph: EmbeddedGraphStore) -> None:
    count = f"SELECT (COUNT(*) AS ?n) WHERE {{ GRAPH <{H}> {{ ?s ?p ?o }} }}"
    for n in (3, 8, 0):
        disk_graph.replace_graph(H, io.BytesIO(_ntriples(n)), RdfFormat.NTRIPLES)
        assert f'"value":"{n}"'.encode() in _run(workers, disk_graph, count).body
    disk_graph.update(f"INSERT DATA {{ GRAPH <{H}> {{ <urn:x-test:a> <urn:x-test:b> 'c' }} }}")
    assert b'"value":"1"' in _run(workers, disk_graph, count).body
    disk_graph.drop_graph(H)
    assert b'"value":"0"' in _run(workers, disk_graph, count).body


class _HeldStream(io.RawIOBase):
    """N-Triples that stop half-way until ``release`` is set."""

    def __init__(self, first: bytes, rest: bytes) -> None:
        self._parts = [first, rest]
        self.halfway = threading.Event()
        self.release = threading.Event()

    def readable(self) -> bool:
        return True

    def readinto(self, buffer) -> int:  # type: ignore[no-untyped-def]
        if not self._parts:
            return 0
        if len(self._parts) == 1:
            self.halfway.set()
            self.release.wait(30)
        part = self._parts.pop(0)
        size = min(len(part), len(buffer))
        buffer[:size] = part[:size]
        if size < len(part):
            self._parts.insert(0, part[size:])
        return size


def test_a_graph_being_replaced_is_absent_from_worker_queries_never_half_there(
        workers: QueryWorkers, disk_graph: EmbeddedGraphStore) -> None:
    disk_graph.replace_graph(H, io.BytesIO(_ntriples(10, "old")), RdfFormat.NTRIPLES)
    body = _ntriples(4000, "new")
    stream = _HeldStream(body[: len(body) // 2], body[len(body) // 2:])
    replace = threading.Thread(target=disk_graph.replace_graph, args=(H, io.BufferedReader(stream), RdfFormat.NTRIPLES))
    replace.start()
    try:
        assert stream.halfway.wait(30)
        count = "SELECT (COUNT(*) AS ?n) WHERE { ?s ?p ?o }"
        assert b'"value":"0"' in _run(workers, disk_graph, count).body
    finally:
        stream.release.set()
        replace.join()
    assert b'"value":"4000"' in _run(workers, disk_graph, count).body


def test_snapshots_go_once_superseded_and_unread_and_all_with_the_store(
        workers: QueryWorkers, tmp_path: Path) -> None:
    store = EmbeddedGraphStore(tmp_path / "graph")
    snapshots = tmp_path / "graph.snapshots"
    try:
        for n in range(3):
            store.replace_graph(H, io.BytesIO(_ntriples(n + 1)), RdfFormat.NTRIPLES)
            _run(workers, store, "ASK {}")
            assert len(os.listdir(snapshots)) == 1
    finally:
        store.close()
    assert not snapshots.exists()


def test_a_worker_that_ended_while_idle_is_replaced_without_failing_a_query(
        workers: QueryWorkers, disk_graph: EmbeddedGraphStore) -> None:
    _run(workers, disk_graph, "ASK {}")
    while len(workers._idle) < workers.size:  # every worker started and idle
        threading.Event().wait(0.05)
    for pid in workers.pids():
        os.kill(pid, 9)
    for pid in list(workers.pids()):
        while _alive(pid):
            threading.Event().wait(0.02)
    assert _run(workers, disk_graph, "ASK {}").body.endswith(b"true}")
