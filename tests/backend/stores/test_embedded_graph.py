"""Behaviour specific to the embedded pyoxigraph store: the store on disk, its one-process lock,
rollback of an interrupted replace, graphs hidden while they are replaced, the query worker cap."""

from __future__ import annotations

import io
import subprocess
import sys
import textwrap
import threading
import time
from pathlib import Path

import pytest

from campata.stores.graph.base import GraphStoreError, RdfFormat, ResultFormat, SparqlTimeoutError
from campata.stores.graph.embedded import EmbeddedGraphStore

EX = "http://example.org/"
G = "https://campata.example/graph/model/1"
G2 = "https://campata.example/graph/model/2"


def nt(n: int, value: str = "old", start: int = 0) -> bytes:
    return b"".join(f'<{EX}s{i}> <{EX}p> "{value}" .\n'.encode() for i in range(start, start + n))


def values(store: EmbeddedGraphStore, graph: str) -> set[str]:
    return {str(r["o"]) for r in store.select(f"SELECT DISTINCT ?o WHERE {{ GRAPH <{graph}> {{ ?s ?p ?o }} }}")}


def test_store_on_disk_keeps_its_graphs_across_reopening(tmp_path: Path) -> None:
    store = EmbeddedGraphStore(tmp_path / "graph")
    store.replace_graph(G, io.BytesIO(nt(10)), RdfFormat.NTRIPLES)
    store.close()
    reopened = EmbeddedGraphStore(tmp_path / "graph")
    assert reopened.named_graphs() == [G]
    assert reopened.triple_count(G) == 10
    reopened.close()


def test_closed_store_refuses_work(tmp_path: Path) -> None:
    store = EmbeddedGraphStore(tmp_path / "graph")
    store.close()
    with pytest.raises(GraphStoreError, match="closed"):
        store.named_graphs()


def test_second_process_on_the_same_store_gets_a_clear_error(tmp_path: Path) -> None:
    holder = subprocess.Popen(
        [sys.executable, "-c", textwrap.dedent(f"""
            import sys
            from pathlib import Path
            from campata.stores.graph.embedded import EmbeddedGraphStore
            store = EmbeddedGraphStore(Path({str(tmp_path / "graph")!r}))
            print("open", flush=True)
            sys.stdin.read()
        """)],
        stdin=subprocess.PIPE, stdout=subprocess.PIPE, text=True,
    )
    try:
        assert holder.stdout is not None and holder.stdout.readline().strip() == "open"
        with pytest.raises(GraphStoreError, match="already open in another process"):
            EmbeddedGraphStore(tmp_path / "graph")
    finally:
        holder.communicate("", timeout=30)
    EmbeddedGraphStore(tmp_path / "graph").close()  # free again once the holder has gone


CRASHING_REPLACE = """
import sys, time, io
from pathlib import Path
from campata.stores.graph.base import RdfFormat
from campata.stores.graph.embedded import EmbeddedGraphStore

store = EmbeddedGraphStore(Path(sys.argv[1]))
store.replace_graph(sys.argv[2], io.BytesIO(b"".join(
    b'<http://example.org/s%d> <http://example.org/p> "old" .\\n' % i for i in range(500))), RdfFormat.NTRIPLES)


class NeverEnding:
    reads = 0

    def read(self, size=-1):
        self.reads += 1
        if self.reads == 20:
            print("loading", flush=True)
            time.sleep(3600)
        start = self.reads * 1000
        return b"".join(b'<http://example.org/n%d> <http://example.org/p> "new" .\\n' % i for i in range(start, start + 1000))


store.replace_graph(sys.argv[2], NeverEnding(), RdfFormat.NTRIPLES)
"""


def test_a_replace_killed_midway_is_rolled_back_when_the_store_is_next_opened(tmp_path: Path) -> None:
    path = tmp_path / "graph"
    process = subprocess.Popen([sys.executable, "-c", CRASHING_REPLACE, str(path), G], stdout=subprocess.PIPE, text=True)
    try:
        assert process.stdout is not None and process.stdout.readline().strip() == "loading"
        time.sleep(0.3)
    finally:
        process.kill()
        process.wait(timeout=30)
    journal = tmp_path / "graph.journal"
    assert list(journal.glob("*.json")), "the interrupted replace left its journal entry"
    store = EmbeddedGraphStore(path)
    assert values(store, G) == {"old"}
    assert store.triple_count(G) == 500
    assert list(journal.iterdir()) == []
    store.close()


def test_a_load_failing_on_io_keeps_the_old_content(embedded_graph: EmbeddedGraphStore) -> None:
    embedded_graph.replace_graph(G, io.BytesIO(nt(50)), RdfFormat.NTRIPLES)

    class BrokenDisk:
        reads = 0

        def read(self, size: int = -1) -> bytes:
            self.reads += 1
            if self.reads > 3:
                raise OSError("input/output error")
            return nt(100, "new", start=self.reads * 100)

    with pytest.raises(GraphStoreError, match="input/output error"):
        embedded_graph.replace_graph(G, BrokenDisk(), RdfFormat.NTRIPLES)
    assert values(embedded_graph, G) == {"old"}
    assert embedded_graph.triple_count(G) == 50


def test_a_stream_returning_more_than_asked_does_not_crash_the_store(embedded_graph: EmbeddedGraphStore) -> None:
    # 2026-12-14: pyoxigraph 0.5.13 aborted the process when read(n) returned more than n bytes.
    class Generous:
        reads = 0

        def read(self, size: int = -1) -> bytes:
            self.reads += 1
            return nt(5000, "x", start=self.reads * 5000) if self.reads <= 3 else b""

    embedded_graph.replace_graph(G, Generous(), RdfFormat.NTRIPLES)
    assert embedded_graph.triple_count(G) == 15_000


def test_a_graph_being_replaced_is_absent_to_queries_never_half_loaded(embedded_graph: EmbeddedGraphStore) -> None:
    embedded_graph.replace_graph(G, io.BytesIO(nt(20)), RdfFormat.NTRIPLES)
    embedded_graph.replace_graph(G2, io.BytesIO(nt(5, "other", start=1000)), RdfFormat.NTRIPLES)
    loading, release = threading.Event(), threading.Event()

    class SlowUpload:
        reads = 0

        def read(self, size: int = -1) -> bytes:
            self.reads += 1
            if self.reads == 3:
                loading.set()
                release.wait(30)
            if self.reads > 6:
                return b""
            return nt(1000, "new", start=self.reads * 1000)

    errors: list[BaseException] = []

    def replace() -> None:
        try:
            embedded_graph.replace_graph(G, SlowUpload(), RdfFormat.NTRIPLES)
        except BaseException as error:  # noqa: BLE001 - reported below
            errors.append(error)

    worker = threading.Thread(target=replace)
    worker.start()
    try:
        assert loading.wait(30)
        assert embedded_graph.named_graphs() == [G2]
        assert embedded_graph.triple_count(G) == 0
        assert values(embedded_graph, G) == set()
        union = {str(r["o"]) for r in embedded_graph.select("SELECT DISTINCT ?o WHERE { ?s ?p ?o }")}
        assert union == {"other"}
        assert embedded_graph.query("ASK { ?s ?p \"new\" }", ResultFormat.JSON).body.endswith(b"false}")
    finally:
        release.set()
        worker.join(30)
    assert errors == []
    assert values(embedded_graph, G) == {"new"}
    assert embedded_graph.triple_count(G) == 6000
    assert embedded_graph.named_graphs() == sorted([G, G2])


def test_timed_out_queries_still_running_hold_their_worker(embedded_graph: EmbeddedGraphStore) -> None:
    store = EmbeddedGraphStore(None, max_query_threads=1)
    store.replace_graph(G, io.BytesIO(nt(200)), RdfFormat.NTRIPLES)
    blocking = "SELECT (COUNT(*) AS ?n) WHERE { ?a ?b ?c . ?d ?e ?f . ?g ?h ?i }"  # 8 million rows, then one answer
    with pytest.raises(SparqlTimeoutError):
        store.query(blocking, ResultFormat.JSON, timeout_s=0.1)
    # Its worker is still counting: the only slot is taken, so a cheap query waits, then gives up.
    with pytest.raises(SparqlTimeoutError, match="waiting for a query worker"):
        store.query("ASK { ?s ?p ?o }", ResultFormat.JSON, timeout_s=0.1)
    # Untimed internal queries do not need a worker.
    assert store.ask("ASK { ?s ?p ?o }") is True
    # Once the runaway step ends, its worker stops and the slot is free again.
    assert store.query("ASK { ?s ?p ?o }", ResultFormat.JSON, timeout_s=60).body.endswith(b"true}")
    store.close()


def test_torn_journal_entries_are_discarded_on_open(tmp_path: Path) -> None:
    store = EmbeddedGraphStore(tmp_path / "graph")
    store.replace_graph(G, io.BytesIO(nt(3)), RdfFormat.NTRIPLES)
    store.close()
    journal = tmp_path / "graph.journal"
    (journal / "0badc0de.json").write_text('{"graph": ')  # a crash while writing the entry itself
    (journal / "orphan.nt").write_text("")
    reopened = EmbeddedGraphStore(tmp_path / "graph")
    assert reopened.triple_count(G) == 3
    assert list(journal.iterdir()) == []
    reopened.close()


def test_from_gives_the_default_graph_the_query_asks_for(embedded_graph: EmbeddedGraphStore) -> None:
    embedded_graph.replace_graph(G, io.BytesIO(nt(2, "one")), RdfFormat.NTRIPLES)
    embedded_graph.replace_graph(G2, io.BytesIO(nt(3, "two", start=10)), RdfFormat.NTRIPLES)
    assert {r["o"] for r in embedded_graph.select(f"SELECT ?o FROM <{G2}> WHERE {{ ?s ?p ?o }}")} == {"two"}
    # With FROM NAMED only, the default graph is empty (SPARQL 1.1 Query §13.2).
    assert embedded_graph.select(f"SELECT ?o FROM NAMED <{G2}> WHERE {{ ?s ?p ?o }}") == []


def test_a_query_that_cannot_be_evaluated_is_a_client_error(embedded_graph: EmbeddedGraphStore) -> None:
    # pyoxigraph raises RuntimeError for an unknown extension function; `oxigraph serve` answers 500
    # for the same query, which the remote store can only report as a server failure.
    from campata.stores.graph.base import SparqlSyntaxError

    embedded_graph.replace_graph(G, io.BytesIO(nt(2)), RdfFormat.NTRIPLES)
    with pytest.raises(SparqlSyntaxError, match="cannot evaluate"):
        embedded_graph.select("SELECT * WHERE { ?s ?p ?o FILTER(<http://example.org/unknownFunction>(?o)) }")


def test_ping_fails_once_the_store_is_closed() -> None:
    store = EmbeddedGraphStore(None)
    store.ping()
    store.close()
    with pytest.raises(GraphStoreError):
        store.ping()
