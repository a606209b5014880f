"""The embedded graph store: pyoxigraph (RocksDB) inside the platform process, the default.

Services reach it through :class:`~campata.stores.graph.base.GraphStore`; ``campata serve`` opens one
under ``settings.graph_dir``. One process at a time may open a store directory (RocksDB lock).

Guarantees
----------
* **Union default graph.** Queries without ``GRAPH`` see every named graph
  (pyoxigraph ``use_default_graph_as_union=True``), like ``oxigraph serve --union-default-graph``.
  A query with its own ``FROM``/``FROM NAMED`` gets exactly that dataset (SPARQL 1.1 Query §13.2).
* **Replace is all-or-nothing.** :meth:`EmbeddedGraphStore.replace_graph` bulk-loads the new content
  (pyoxigraph ``bulk_load``, several times faster than ``load``). pyoxigraph has no transaction
  spanning a bulk load and no cheap graph rename (``MOVE`` copies every quad in one in-memory
  transaction), so the old content is first dumped to a backup file recorded in a journal beside the
  store, then removed, then the new content is bulk-loaded. Bad RDF or a failing load puts the backup
  back before the error is raised; a process that dies mid-way is rolled back from the journal when
  the store is next opened. While a replace runs, queries see that graph as absent (their dataset
  leaves it out), never half-loaded.
* **No federation, no fetching.** A query with ``SERVICE`` and an update with ``LOAD`` are refused
  (:class:`SparqlServiceNotAllowedError`): pyoxigraph would otherwise fetch any URL (or read any
  ``file:`` path) the text names, from inside the platform. Graphs are loaded with
  :meth:`EmbeddedGraphStore.replace_graph`.
* **Query time limit.** pyoxigraph's Python API has no query timeout or cancellation (oxigraph issue
  #1926: only the Rust API and ``oxigraph serve --timeout-s`` have one). A query with ``timeout_s``
  runs in a worker thread (pyoxigraph releases the GIL while evaluating): the caller gets
  :class:`SparqlTimeoutError` at the deadline, always. Evaluation that produces solutions one by one
  stops within one solution of the deadline. Evaluation that must finish a blocking step before its
  first solution (ORDER BY, GROUP BY, aggregates over a huge join) cannot be interrupted: it runs to
  the end of that step in its worker thread, then stops. At most ``max_query_threads`` such workers
  run at once; past that, new timed queries wait for a free worker within their own time limit.
  Queries from clients (``/sparql``) therefore run in query worker processes instead, which are
  killed at the deadline (:mod:`.query_workers`).
* **Snapshots for query workers.** A worker process cannot open the store itself (one process per
  store; a read-only opening beside a writer is undefined behaviour in pyoxigraph). It reads a
  snapshot: a RocksDB checkpoint (pyoxigraph ``backup``: hard links to the immutable table files,
  cheap on the same file system) under ``<store>.snapshots/``, opened read-only; for a store in
  memory, an N-Quads dump loaded by the worker. A snapshot is taken for the first worker query after
  a write and shared by the queries that follow until the next write (every write moves the store's
  *generation* on), so a query always sees every write that finished before it started. A graph
  being replaced while a snapshot is taken stays absent from the queries that read it.
"""

from __future__ import annotations

import contextlib
import json
import os
import shutil
import tempfile
import threading
import time
import uuid
from collections.abc import Callable, Iterator
from dataclasses import dataclass
from pathlib import Path
from typing import BinaryIO, TypeVar

import pyoxigraph as ox

from . import _answers
from .geosparql import GEOSPARQL_FUNCTIONS
from .base import (
    Dataset,
    GraphStore,
    GraphStoreError,
    GraphStoreLockedError,
    QueryForm,
    RdfFormat,
    RdfSyntaxError,
    ResultFormat,
    Row,
    SerializedResult,
    SparqlSyntaxError,
    SparqlTimeoutError,
    has_dataset_clause,
    query_form,
    refuse_load,
    refuse_service,
)

T = TypeVar("T")

_RDF_FORMATS = {RdfFormat.NTRIPLES: ox.RdfFormat.N_TRIPLES, RdfFormat.TURTLE: ox.RdfFormat.TURTLE}


FLUSH_EVERY_UPDATES = 100
FLUSH_AFTER_S = 30.0
"""How often SPARQL updates are flushed to disk at the latest (see `_flush_now_and_then`)."""


class EmbeddedGraphStore(GraphStore):
    """pyoxigraph store at ``path`` (created if missing), or in memory when ``path`` is None.

    ``read_only`` opens an existing store that nothing writes any more (a query worker's snapshot)."""

    def __init__(self, path: Path | None, *, max_query_threads: int = 4, read_only: bool = False) -> None:
        self._path = Path(path) if path is not None else None
        try:
            if read_only:
                if self._path is None:
                    raise ValueError("only a store on disk can be opened read-only")
                self._store: ox.Store | None = ox.Store.read_only(str(self._path))
            else:
                if self._path is not None:
                    self._path.parent.mkdir(parents=True, exist_ok=True)  # RocksDB creates only the last level
                self._store = ox.Store(str(self._path)) if self._path else ox.Store()
        except OSError as error:
            if "lock" in str(error).lower():
                raise GraphStoreLockedError(
                    f"the graph store at {self._path} is already open in another process "
                    "(one process at a time may write an embedded store; point the other one at a "
                    "SPARQL endpoint or stop it)"
                ) from error
            raise GraphStoreError(f"cannot open the graph store at {self._path}: {error}") from error
        self._write_lock = threading.RLock()
        self._hidden: frozenset[str] = frozenset()
        self._query_slots = threading.BoundedSemaphore(max_query_threads)
        self._generation = 0
        """Moves on after every write: a snapshot of an older generation is out of date."""
        self._unflushed = 0
        self._unflushed_since = 0.0
        self._snapshots: _Snapshots | None = None
        self._snapshots_lock = threading.Lock()
        if read_only:
            self._journal_dir = None
            return
        self._journal_dir = self._path.with_name(self._path.name + ".journal") if self._path else None
        self._recover()
        if self._path is not None:
            # Snapshots of an earlier process are no one's: the store is open here only.
            shutil.rmtree(self._path.with_name(self._path.name + ".snapshots"), ignore_errors=True)

    # ---- reads ----------------------------------------------------------------------------------

    def query(
        self,
        query: str,
        result_format: ResultFormat,
        *,
        timeout_s: float | None = None,
        limit: int | None = None,
        dataset: Dataset | None = None,
    ) -> SerializedResult:
        form = query_form(query)
        _answers.check_format(form, result_format)
        return self._evaluate(
            query, lambda c: _answers.serialize(c, form, result_format), timeout_s=timeout_s, limit=limit,
            dataset=dataset,
        )

    def select(self, query: str, *, timeout_s: float | None = None) -> list[Row]:
        if query_form(query) is not QueryForm.SELECT:
            raise SparqlSyntaxError("select() needs a SELECT query")
        return self._evaluate(query, _answers.rows, timeout_s=timeout_s, limit=None)

    def ask(self, query: str, *, timeout_s: float | None = None) -> bool:
        if query_form(query) is not QueryForm.ASK:
            raise SparqlSyntaxError("ask() needs an ASK query")
        return self._evaluate(query, lambda c: bool(c.boolean), timeout_s=timeout_s, limit=None)

    def named_graphs(self) -> list[str]:
        hidden = self._hidden
        return sorted(
            g.value
            for g in self._call(lambda store: list(store.named_graphs()))
            if isinstance(g, ox.NamedNode) and g.value not in hidden
        )

    def dump_graph(self, graph_iri: str, path: Path) -> None:
        graph = _named_node(graph_iri)
        self._call(lambda store: store.dump(str(path), ox.RdfFormat.N_TRIPLES, from_graph=graph))

    def triple_count(self, graph_iri: str | None = None) -> int:
        if graph_iri is None:
            text = "SELECT (COUNT(*) AS ?n) WHERE { GRAPH ?g { ?s ?p ?o } }"
        else:
            text = f"SELECT (COUNT(*) AS ?n) WHERE {{ GRAPH {_iri(graph_iri)} {{ ?s ?p ?o }} }}"
        (row,) = self.select(text)
        return int(row["n"] or 0)

    def _evaluate(
        self,
        query: str,
        finish: Callable[[_answers.Collected], T],
        *,
        timeout_s: float | None,
        limit: int | None,
        dataset: Dataset | None = None,
    ) -> T:
        """Evaluate, collect and ``finish`` (serialise or convert) the answer, all in one thread:
        pyoxigraph answer objects must be used and dropped by the thread that made them."""
        refuse_service(query)
        _answers.check_limits(timeout_s, limit)
        store = self._open_store()
        options = self._dataset(store, query, dataset)

        def work(cancelled: Callable[[], bool], deadline: float | None) -> T:
            try:
                collected = _answers.collect(
                    store.query(query, custom_functions=GEOSPARQL_FUNCTIONS, **options),
                    limit=limit, deadline=deadline, cancelled=cancelled,
                )
            except SyntaxError as error:
                raise SparqlSyntaxError(str(error)) from None
            except RuntimeError as error:  # pyoxigraph: the query parses but cannot be evaluated
                raise SparqlSyntaxError(f"cannot evaluate the query: {error}") from None
            except OSError as error:
                raise GraphStoreError(f"the graph store failed: {error}") from None
            return finish(collected)

        return self._with_deadline(work, timeout_s)

    def _dataset(self, store: ox.Store, query: str, dataset: Dataset | None = None) -> dict[str, object]:
        """Query options: the dataset the protocol names (it replaces the query's own, SPARQL 1.1
        Protocol §2.1.4); else none when the query names its own (FROM / FROM NAMED, SPARQL 1.1
        Query §13.2); else the union default graph. Graphs being replaced right now are left out."""
        hidden = self._hidden
        if dataset is not None:
            return {
                "default_graph": [_named_node(g) for g in dataset.default_graphs if g not in hidden],
                "named_graphs": [_named_node(g) for g in dataset.named_graphs if g not in hidden],
            }
        if has_dataset_clause(query):
            return {}
        if not hidden:
            return {"use_default_graph_as_union": True}
        visible = [g for g in store.named_graphs() if not (isinstance(g, ox.NamedNode) and g.value in hidden)]
        return {"default_graph": [ox.DefaultGraph(), *visible], "named_graphs": visible}

    def _with_deadline(self, work: Callable[[Callable[[], bool], float | None], T], timeout_s: float | None) -> T:
        """Run ``work(cancelled, deadline)``; past ``timeout_s`` raise SparqlTimeoutError (see module doc)."""
        if timeout_s is None:
            return work(lambda: False, None)
        deadline = time.monotonic() + timeout_s
        if not self._query_slots.acquire(timeout=max(timeout_s, 0.0)):
            raise SparqlTimeoutError("the query ran past its time limit waiting for a query worker")
        outcome: dict[str, object] = {}
        done = threading.Event()
        cancel = threading.Event()

        def target() -> None:
            try:
                outcome["value"] = work(cancel.is_set, deadline)
            except BaseException as error:  # noqa: BLE001 - handed to the calling thread
                outcome["error"] = _without_tracebacks(error)
            finally:
                self._query_slots.release()
                done.set()

        threading.Thread(target=target, name="campata-graph-query", daemon=True).start()
        if not done.wait(max(deadline - time.monotonic(), 0.0)):
            cancel.set()
            raise SparqlTimeoutError(f"the query ran past its time limit of {timeout_s:g} s")
        if "error" in outcome:
            raise outcome["error"]  # type: ignore[misc]
        return outcome["value"]  # type: ignore[return-value]

    # ---- query workers --------------------------------------------------------------------------

    @contextlib.contextmanager
    def worker_reader(self) -> Iterator[EmbeddedSnapshot]:
        """A snapshot of the store as it is now for query workers (see the module doc), kept until
        the context ends."""
        store = self._open_store()
        with self._snapshots_lock:
            if self._snapshots is None:
                root = (self._path.with_name(self._path.name + ".snapshots") if self._path is not None
                        else Path(tempfile.mkdtemp(prefix="campata-graph-snapshots-")))
                self._snapshots = _Snapshots(root, lambda target: self._take_snapshot(store, target),
                                             lambda: (self._generation, self._hidden))
            snapshots = self._snapshots
        with snapshots.reading() as (path, torn):
            yield EmbeddedSnapshot(str(path), in_memory=self._path is None, hidden=torn | self._hidden)

    def _take_snapshot(self, store: ox.Store, target: Path) -> Path:
        """Write a snapshot into the new directory ``target``; the path a worker opens."""
        try:
            if self._path is not None:
                store.backup(str(target))
                return target
            target.mkdir(parents=True)
            dump = target / "dataset.nq"
            store.dump(str(dump), ox.RdfFormat.N_QUADS)
            return dump
        except OSError as error:
            raise GraphStoreError(f"cannot snapshot the graph store for a query worker: {error}") from error

    # ---- writes ---------------------------------------------------------------------------------

    def update(self, update: str) -> None:
        refuse_load(update)
        with self._write_lock:
            try:
                store = self._open_store()
                store.update(update)
                self._flush_now_and_then(store)
            except SyntaxError as error:
                raise SparqlSyntaxError(str(error)) from None
            except OSError as error:
                raise GraphStoreError(f"the graph store failed: {error}") from error
            finally:
                self._generation += 1

    def _flush_now_and_then(self, store: ox.Store) -> None:
        """Write RocksDB's buffers of updates to disk every FLUSH_EVERY_UPDATES updates or
        FLUSH_AFTER_S seconds. Unflushed, they grow the process with every photo ingested: 800
        updates of 60 triples (13 KB) took it from 65 to 113 MiB resident, flushed every 100 to
        81 MiB, in the same time (1.6-1.7 s, 2026-12-20)."""
        if self._path is None:
            return
        self._unflushed += 1
        now = time.monotonic()
        if self._unflushed == 1:
            self._unflushed_since = now
        if self._unflushed >= FLUSH_EVERY_UPDATES or now - self._unflushed_since >= FLUSH_AFTER_S:
            store.flush()
            self._unflushed = 0

    def replace_graph(self, graph_iri: str, data: Path | BinaryIO, rdf_format: RdfFormat) -> None:
        graph = _named_node(graph_iri)
        ox_format = _RDF_FORMATS[RdfFormat(rdf_format)]
        store = self._open_store()
        with self._write_lock, self._hiding(graph_iri), self._journal(store, graph):
            try:
                store.remove_graph(graph)
                store.add_graph(graph)  # a graph replaced by empty content still exists, as over HTTP
                if isinstance(data, (str, os.PathLike)):
                    store.bulk_load(path=os.fspath(data), format=ox_format, to_graph=graph)
                else:
                    store.bulk_load(_SizeBoundReader(data), format=ox_format, to_graph=graph)
            except (SyntaxError, ValueError) as error:
                raise RdfSyntaxError(f"invalid {ox_format.name} for graph <{graph_iri}>: {error}") from None
            except OSError as error:
                raise GraphStoreError(f"loading graph <{graph_iri}> failed: {error}") from error

    def drop_graph(self, graph_iri: str) -> None:
        graph = _named_node(graph_iri)
        with self._write_lock:
            try:
                self._call(lambda store: store.remove_graph(graph))
            finally:
                self._generation += 1

    # ---- replace machinery ----------------------------------------------------------------------

    @contextlib.contextmanager
    def _hiding(self, graph_iri: str) -> Iterator[None]:
        self._hidden = self._hidden | {graph_iri}
        try:
            yield
        finally:
            self._generation += 1  # before the graph shows again: a snapshot from now on has it whole
            self._hidden = self._hidden - {graph_iri}

    @contextlib.contextmanager
    def _journal(self, store: ox.Store, graph: ox.NamedNode) -> Iterator[None]:
        """Back up ``graph`` (when it exists) around a replace; put the backup back if the replace
        fails. For a store on disk the replace is recorded in the journal first, so that
        :meth:`_recover` rolls it back after a crash; the record goes once the outcome is durable."""
        exists = store.contains_named_graph(graph)
        with contextlib.ExitStack() as cleanup:
            if self._journal_dir is None:
                tmp = Path(cleanup.enter_context(tempfile.TemporaryDirectory(prefix="campata-graph-backup-")))
                entry, backup = None, tmp / "backup.nt"
            else:
                self._journal_dir.mkdir(parents=True, exist_ok=True)
                entry_id = uuid.uuid4().hex
                entry, backup = self._journal_dir / f"{entry_id}.json", self._journal_dir / f"{entry_id}.nt"
            if not exists:
                backup = None
            if backup is not None:
                store.dump(str(backup), ox.RdfFormat.N_TRIPLES, from_graph=graph)
            if entry is not None:
                if backup is not None:
                    _fsync_file(backup)
                _write_durably(entry, json.dumps({"graph": graph.value, "backup": backup.name if backup else None}))
            try:
                yield
                store.flush()
            except BaseException:
                self._restore(store, graph, backup)  # if this fails too, the journal entry stays
                _forget(entry, backup)
                raise
            _forget(entry, backup)

    def _restore(self, store: ox.Store, graph: ox.NamedNode, backup: Path | None) -> None:
        store.remove_graph(graph)
        if backup is not None:
            store.bulk_load(path=str(backup), format=ox.RdfFormat.N_TRIPLES, to_graph=graph)
        store.flush()

    def _recover(self) -> None:
        """Roll back every replace the journal says was interrupted (the process died mid-way)."""
        if self._journal_dir is None or not self._journal_dir.is_dir():
            return
        store = self._open_store()
        for entry in sorted(self._journal_dir.glob("*.json")):
            try:
                record = json.loads(entry.read_text())
            except (OSError, ValueError):
                entry.unlink(missing_ok=True)  # torn write: the replace had not started
                continue
            backup = self._journal_dir / record["backup"] if record.get("backup") else None
            self._restore(store, ox.NamedNode(record["graph"]), backup if backup and backup.exists() else None)
            entry.unlink()
        for leftover in self._journal_dir.glob("*.nt"):
            if not leftover.with_suffix(".json").exists():
                leftover.unlink()

    # ---- plumbing -------------------------------------------------------------------------------

    def _open_store(self) -> ox.Store:
        if self._store is None:
            raise GraphStoreError("the graph store is closed")
        return self._store

    def _call(self, action: Callable[[ox.Store], T]) -> T:
        try:
            return action(self._open_store())
        except OSError as error:
            raise GraphStoreError(f"the graph store failed: {error}") from error

    def close(self) -> None:
        """Flush and release the store (and its directory lock once no query thread still holds it)."""
        store, self._store = self._store, None
        if self._snapshots is not None:
            self._snapshots.remove_all()
        if store is not None and self._path is not None and self._journal_dir is not None:
            with contextlib.suppress(OSError):
                store.flush()


@dataclass(frozen=True)
class EmbeddedSnapshot:
    """A snapshot of an embedded store as a query worker opens it (a ``WorkerReader``): a
    checkpoint directory opened read-only, or an N-Quads dump loaded into memory (``in_memory``);
    ``hidden`` are the graphs its queries leave out."""

    path: str
    in_memory: bool
    hidden: frozenset[str]

    @property
    def key(self) -> tuple[object, ...]:
        return ("embedded", self.path)

    def open(self) -> EmbeddedGraphStore:
        if not self.in_memory:
            return EmbeddedGraphStore(Path(self.path), read_only=True)
        store = EmbeddedGraphStore(None)
        store._open_store().bulk_load(path=self.path, format=ox.RdfFormat.N_QUADS)
        return store

    def prepare(self, store: GraphStore) -> None:
        assert isinstance(store, EmbeddedGraphStore)
        store._hidden = self.hidden


class _Snapshots:
    """The snapshots of one store under ``root``: the current one, of the store's latest
    generation, and older ones still read by running queries, each removed once superseded and
    unread. ``take(target)`` writes one; ``state()`` reads the store's (generation, hidden graphs)."""

    def __init__(self, root: Path, take: Callable[[Path], Path],
                 state: Callable[[], tuple[int, frozenset[str]]]) -> None:
        self._root = root
        self._take = take
        self._state = state
        self._lock = threading.Lock()
        self._current: tuple[int, Path, frozenset[str]] | None = None
        """(generation, path, graphs that may be half-written in it)."""
        self._readers: dict[Path, int] = {}

    @contextlib.contextmanager
    def reading(self) -> Iterator[tuple[Path, frozenset[str]]]:
        """The current snapshot (taken now when the store's generation has moved on) and the graphs
        that may be half-written in it."""
        with self._lock:
            generation, _ = self._state()
            if self._current is None or self._current[0] != generation:
                self._replace_current()
            _, path, torn = self._current  # type: ignore[misc]
            self._readers[path] += 1
        try:
            yield path, torn
        finally:
            with self._lock:
                self._readers[path] -= 1
                self._remove_if_unread(path)

    def _replace_current(self) -> None:
        """Take a snapshot during which no write finished (a replace that both started and finished
        while it was taken could be half in it unseen); the graphs hidden before or after the taking
        are those a replace was writing meanwhile."""
        self._root.mkdir(parents=True, exist_ok=True)
        while True:
            generation, hidden_before = self._state()
            target = self._root / f"{generation}-{uuid.uuid4().hex[:12]}"
            path = self._take(target)
            generation_after, hidden_after = self._state()
            if generation_after == generation:
                break
            shutil.rmtree(target, ignore_errors=True)
        old, self._current = self._current, (generation, path, hidden_before | hidden_after)
        self._readers[path] = 0
        if old is not None:
            self._remove_if_unread(old[1])

    def _remove_if_unread(self, path: Path) -> None:
        if self._readers.get(path, 0) == 0 and (self._current is None or self._current[1] != path):
            self._readers.pop(path, None)
            shutil.rmtree(path if path.parent == self._root else path.parent, ignore_errors=True)

    def remove_all(self) -> None:
        with self._lock:
            self._current = None
            self._readers.clear()
            shutil.rmtree(self._root, ignore_errors=True)


def _named_node(iri: str) -> ox.NamedNode:
    try:
        return ox.NamedNode(iri)
    except ValueError as error:
        raise ValueError(f"not a valid graph IRI: {iri!r} ({error})") from None


def _iri(iri: str) -> str:
    """``<iri>`` for SPARQL text, validated by pyoxigraph so it cannot break out of the brackets."""
    return str(_named_node(iri))


class _SizeBoundReader:
    """Never hands pyoxigraph more bytes than it asked for.

    pyoxigraph 0.5.13 panics, aborting the whole process, when a Python ``read(n)`` returns more
    than ``n`` bytes (python/src/io.rs: "range end index ... out of range for slice"). Streams from
    the network or from user code may do exactly that, so every stream goes through this.
    """

    def __init__(self, stream: BinaryIO) -> None:
        self._stream = stream
        self._pending = b""

    def readable(self) -> bool:
        return True

    def read(self, size: int = -1) -> bytes:
        if size is None or size < 0:
            data, self._pending = self._pending + (self._stream.read() or b""), b""
            return data
        if not self._pending:
            self._pending = self._stream.read(size) or b""
        data, self._pending = self._pending[:size], self._pending[size:]
        return bytes(data)


def _without_tracebacks(error: BaseException) -> BaseException:
    """Drop the tracebacks of ``error`` and its chain: their frames hold pyoxigraph iterators, which
    must be released by the worker thread, not by whichever thread frees the exception later."""
    seen: set[int] = set()
    link: BaseException | None = error
    while link is not None and id(link) not in seen:
        seen.add(id(link))
        link.__traceback__ = None
        link = link.__cause__ or link.__context__
    return error


def _forget(entry: Path | None, backup: Path | None) -> None:
    """Remove a settled journal entry: the record first, so a crash in between leaves no rollback."""
    if entry is not None:
        entry.unlink(missing_ok=True)
        if backup is not None:
            backup.unlink(missing_ok=True)


def _fsync_file(path: Path) -> None:
    with open(path, "rb") as f:
        os.fsync(f.fileno())


def _write_durably(path: Path, text: str) -> None:
    tmp = path.with_suffix(".tmp")
    with open(tmp, "w", encoding="utf-8") as f:
        f.write(text)
        f.flush()
        os.fsync(f.fileno())
    os.replace(tmp, path)
    fd = os.open(path.parent, os.O_RDONLY)
    try:
        os.fsync(fd)
    finally:
        os.close(fd)
