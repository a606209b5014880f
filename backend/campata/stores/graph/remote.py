"""The remote graph store: any SPARQL 1.1 Query, Update and Graph Store HTTP Protocol endpoint.

Used when one machine is outgrown (Oxigraph server, Fuseki, GraphDB, QLever, Neptune...); tested
against ``oxigraph serve --union-default-graph`` and Apache Jena Fuseki 5.6 with TDB2 (the graph
store conformance suite runs on both). The server must answer queries over the union of its named
graphs by default, as the embedded store does (Oxigraph: ``--union-default-graph``; Fuseki:
``tdb2:unionDefaultGraph true``; GraphDB and Neptune do it by default). How such a server treats a
query's own ``FROM`` is its own: Oxigraph 0.5 with ``--union-default-graph`` keeps the union as
default graph despite ``FROM`` (it honours ``FROM NAMED``), where Fuseki and the embedded store follow
SPARQL 1.1 Query §13.2; a ``dataset`` given with the query (protocol parameters, which replace the
query's own) is honoured by both servers.

Protocol use: queries go by GET (SPARQL 1.1 Protocol §2.1.1), or POSTed form-encoded when long
(§2.1.2), asking for SPARQL JSON results or N-Triples; updates are POSTed as ``application/sparql-update`` (§2.2.2); a graph is
replaced with ``PUT ?graph=<iri>`` streaming the file and removed with ``DELETE ?graph=<iri>``
(Graph Store HTTP Protocol §5.3, §5.4). Answers are parsed by pyoxigraph as they stream in, cut at
``limit`` and re-serialised by the same code as the embedded store's, so both answer alike.

A query with ``SERVICE`` is refused before it is sent, as by the embedded store.

Errors: HTTP 400 is :class:`SparqlSyntaxError` (with pyoxigraph's parser's message where it finds
the error too, so that it reads alike whatever the server) or :class:`RdfSyntaxError` for a graph upload;
connection failures and 5xx are :class:`GraphStoreError`; a query past its time limit is
:class:`SparqlTimeoutError`. The time limit is enforced here (the connection is dropped at the
deadline, checked between solutions and on every network read); stopping the evaluation on the server is
the server's business (``oxigraph serve --timeout-s``; Fuseki's ``arq:queryTimeout``). A query the
server stops at its own limit is :class:`SparqlTimeoutError` too, whether the server says so in its
status (Fuseki: 503 ``Query timed out``) or at the end of an answer it had begun. A graph replace
is all-or-nothing when the server's PUT is (Oxigraph applies it in one transaction, Fuseki with TDB2
in one write transaction: the conformance suite checks a bad upload keeps the old graph on both).

Queries from clients (``/sparql``) are sent by a query worker process (:mod:`.query_workers`, reading
:class:`RemoteEndpoints`): at the deadline the worker is killed, which closes the connection, and
what the worker reads of the answer counts against its memory limit. What the server does with a
query whose client has gone is the server's: Oxigraph 0.5 goes on evaluating it (oxigraph issue
#1874), and its ``--timeout-s`` does not stop an evaluation that has no solution yet either
(measured with 0.5.13 on a cartesian product under ``COUNT`` or an unsatisfiable ``FILTER``);
Fuseki 5.6 stops such a ``COUNT`` at its ``arq:queryTimeout`` after the client has gone (measured:
a 3 s limit, the client gone at 1 s, 503 logged at 3.02 s and the server idle from then on).
"""

from __future__ import annotations

import contextlib
import os
import time
from collections.abc import Iterator
from dataclasses import dataclass
from urllib.parse import urlencode
from pathlib import Path
from typing import BinaryIO

import httpx
import pyoxigraph as ox

from . import _answers
from .base import (
    Dataset,
    GraphStore,
    GraphStoreError,
    QueryForm,
    RdfFormat,
    RdfSyntaxError,
    ResultFormat,
    Row,
    SerializedResult,
    SparqlSyntaxError,
    SparqlTimeoutError,
    query_form,
    refuse_load,
    refuse_service,
)

_SOLUTIONS_ACCEPT = "application/sparql-results+json, application/sparql-results+xml;q=0.8"
_GRAPH_ACCEPT = "application/n-triples, text/turtle;q=0.8"
_UPLOAD_CHUNK_BYTES = 1024 * 1024
_MAX_GET_URL_CHARS = 2000
"""Longest query URL sent with GET; longer queries are POSTed (URLs past ~2 KB are cut by proxies)."""


class RemoteGraphStore(GraphStore):
    """SPARQL 1.1 endpoints: ``query_url``, ``update_url``, ``store_url`` (Graph Store Protocol).

    ``timeout_s`` bounds each query (a query's own ``timeout_s`` replaces it); ``write_timeout_s``
    bounds updates, graph uploads and drops, which take long on big graphs (a server answers a PUT
    only once the graph is loaded) and must not be abandoned half-way by an impatient client.
    """

    def __init__(
        self,
        query_url: str,
        update_url: str,
        store_url: str,
        timeout_s: float = 30.0,
        *,
        write_timeout_s: float = 3600.0,
        connect_timeout_s: float = 5.0,
    ) -> None:
        self.query_url = query_url
        self.update_url = update_url
        self.store_url = store_url
        self.timeout_s = timeout_s
        self.write_timeout_s = write_timeout_s
        self._connect_timeout_s = connect_timeout_s
        self._client = httpx.Client(timeout=self._timeout(timeout_s), follow_redirects=False)

    def _timeout(self, seconds: float) -> httpx.Timeout:
        return httpx.Timeout(seconds, connect=min(self._connect_timeout_s, seconds))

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
        collected = self._collect(query, form, timeout_s=timeout_s, limit=limit, dataset=dataset)
        return _answers.serialize(collected, form, result_format)

    def select(self, query: str, *, timeout_s: float | None = None) -> list[Row]:
        if query_form(query) is not QueryForm.SELECT:
            raise SparqlSyntaxError("select() needs a SELECT query")
        return _answers.rows(self._collect(query, QueryForm.SELECT, timeout_s=timeout_s, limit=None))

    def ask(self, query: str, *, timeout_s: float | None = None) -> bool:
        if query_form(query) is not QueryForm.ASK:
            raise SparqlSyntaxError("ask() needs an ASK query")
        return bool(self._collect(query, QueryForm.ASK, timeout_s=timeout_s, limit=None).boolean)

    def named_graphs(self) -> list[str]:
        rows = self.select("SELECT DISTINCT ?g WHERE { GRAPH ?g { } }")
        return sorted(str(row["g"]) for row in rows if row["g"] is not None and not str(row["g"]).startswith("_:"))

    def dump_graph(self, graph_iri: str, path: Path) -> None:
        """A Graph Store Protocol GET of the graph, streamed to ``path``."""
        _iri(graph_iri)
        try:
            with self._client.stream("GET", self.store_url, params={"graph": graph_iri},
                                     headers={"Accept": RdfFormat.NTRIPLES.value},
                                     timeout=self._timeout(self.write_timeout_s)) as response:
                if response.status_code == 404:
                    Path(path).write_bytes(b"")
                    return
                if response.status_code >= 300:
                    response.read()
                    self._raise_for_status(response, syntax_error=SparqlSyntaxError, action=f"reading graph <{graph_iri}>")
                with open(path, "wb") as out:
                    for chunk in response.iter_bytes(1 << 20):
                        out.write(chunk)
        except httpx.HTTPError as error:
            raise GraphStoreError(f"reading graph <{graph_iri}> from {self.store_url} failed: {error}") from error

    def triple_count(self, graph_iri: str | None = None) -> int:
        if graph_iri is None:
            text = "SELECT (COUNT(*) AS ?n) WHERE { GRAPH ?g { ?s ?p ?o } }"
        else:
            text = f"SELECT (COUNT(*) AS ?n) WHERE {{ GRAPH {_iri(graph_iri)} {{ ?s ?p ?o }} }}"
        (row,) = self.select(text)
        return int(row["n"] or 0)

    def _collect(
        self, query: str, form: QueryForm, *, timeout_s: float | None, limit: int | None,
        dataset: Dataset | None = None,
    ) -> _answers.Collected:
        refuse_service(query)
        _answers.check_limits(timeout_s, limit)
        seconds = self.timeout_s if timeout_s is None else timeout_s
        deadline = time.monotonic() + seconds
        accept = _GRAPH_ACCEPT if form.returns_graph else _SOLUTIONS_ACCEPT
        # SPARQL 1.1 Protocol §2.1.1 (GET) for short queries, §2.1.2 (POST form) past a safe URL
        # length; a dataset goes as default-graph-uri / named-graph-uri (§2.1.4).
        params: list[tuple[str, str]] = [("query", query)]
        if dataset is not None:
            params += [("default-graph-uri", g) for g in dataset.default_graphs]
            params += [("named-graph-uri", g) for g in dataset.named_graphs]
        headers = {"Accept": accept}
        if len(self.query_url) + len(urlencode(params)) < _MAX_GET_URL_CHARS:
            request: dict[str, object] = {"method": "GET", "params": params}
        else:
            request = {"method": "POST", "content": urlencode(params).encode()}
            headers["Content-Type"] = "application/x-www-form-urlencoded"
        try:
            with self._client.stream(
                url=self.query_url,
                headers=headers,
                timeout=self._timeout(seconds),
                **request,  # type: ignore[arg-type]
            ) as response:
                if response.status_code == 400:
                    response.read()
                    raise SparqlSyntaxError(_syntax_error_message(query, response.text.strip()))
                self._raise_for_status(response, syntax_error=SparqlSyntaxError, action="query")
                reader = _DeadlineReader(response.iter_bytes(), deadline)
                media_type = response.headers.get("content-type", "").split(";")[0].strip()
                try:
                    answer = _parse_answer(reader, media_type, form)
                    return _answers.collect(answer, limit=limit, deadline=deadline)
                except SyntaxError as error:
                    if reader.timed_out or _stopped_by_the_server(str(error), reader.tail):
                        raise SparqlTimeoutError("the query ran past its time limit") from None
                    raise GraphStoreError(f"the SPARQL endpoint sent a malformed answer: {error}") from None
                except OSError as error:
                    if reader.timed_out:
                        raise SparqlTimeoutError(f"the query ran past its time limit of {seconds:g} s") from None
                    raise GraphStoreError(f"reading the SPARQL answer failed: {error}") from None
        except httpx.TimeoutException:
            raise SparqlTimeoutError(f"the query ran past its time limit of {seconds:g} s") from None
        except httpx.HTTPError as error:
            raise GraphStoreError(f"the SPARQL endpoint {self.query_url} is unreachable: {error}") from error

    # ---- writes ---------------------------------------------------------------------------------

    def update(self, update: str) -> None:
        refuse_load(update)
        self._send(
            "POST",
            self.update_url,
            content=update.encode("utf-8"),
            headers={"Content-Type": "application/sparql-update"},
            syntax_error=SparqlSyntaxError,
            action="update",
        )

    def replace_graph(self, graph_iri: str, data: Path | BinaryIO, rdf_format: RdfFormat) -> None:
        _iri(graph_iri)
        media_type = RdfFormat(rdf_format).value
        with contextlib.ExitStack() as stack:
            if isinstance(data, (str, os.PathLike)):
                # A file goes with its Content-Length (httpx reads the size), streamed from disk.
                body: object = stack.enter_context(open(data, "rb"))
            else:
                body = _chunks(data)  # unknown length: chunked transfer encoding
            # A server may answer a bad graph before reading all of it and then close the connection
            # without a `Connection: close` (Fuseki 5.6 on Jetty 12 does): one kept for the next
            # request would fail it, so this connection serves this upload only (RFC 9112 §9.6).
            self._send(
                "PUT",
                self.store_url,
                params={"graph": graph_iri},
                content=body,
                headers={"Content-Type": media_type, "Connection": "close"},
                syntax_error=RdfSyntaxError,
                action=f"replacing graph <{graph_iri}>",
            )

    def drop_graph(self, graph_iri: str) -> None:
        _iri(graph_iri)
        self._send(
            "DELETE",
            self.store_url,
            params={"graph": graph_iri},
            syntax_error=SparqlSyntaxError,
            action=f"dropping graph <{graph_iri}>",
            missing_ok=True,
        )

    def close(self) -> None:
        self._client.close()

    @contextlib.contextmanager
    def worker_reader(self) -> Iterator[RemoteEndpoints]:
        """The endpoints, for a query worker to send queries to itself."""
        yield RemoteEndpoints(self.query_url, self.update_url, self.store_url, self.timeout_s, self._connect_timeout_s)

    # ---- plumbing -------------------------------------------------------------------------------

    def _send(
        self,
        method: str,
        url: str,
        *,
        syntax_error: type[ValueError],
        action: str,
        missing_ok: bool = False,
        **request: object,
    ) -> None:
        try:
            response = self._client.request(
                method, url, timeout=self._timeout(self.write_timeout_s), **request  # type: ignore[arg-type]
            )
        except httpx.TimeoutException as error:
            raise GraphStoreError(f"{action} at {url} timed out after {self.write_timeout_s:g} s") from error
        except httpx.HTTPError as error:
            raise GraphStoreError(f"the SPARQL endpoint {url} is unreachable: {error}") from error
        if missing_ok and response.status_code == 404:
            return
        self._raise_for_status(response, syntax_error=syntax_error, action=action)

    @staticmethod
    def _raise_for_status(response: httpx.Response, *, syntax_error: type[ValueError], action: str) -> None:
        if response.status_code < 300:
            return
        response.read()
        message = response.text.strip()[:2000] or response.reason_phrase
        if response.status_code == 400:
            raise syntax_error(message)
        if response.status_code in (408, 504) or _stopped_by_the_server(message, b""):
            raise SparqlTimeoutError(f"{action}: the endpoint gave up ({response.status_code}): {message}")
        raise GraphStoreError(f"{action} failed at {response.request.url} ({response.status_code}): {message}")


@dataclass(frozen=True)
class RemoteEndpoints:
    """The SPARQL endpoints of a remote store, as a query worker opens them (a ``WorkerReader``)."""

    query_url: str
    update_url: str
    store_url: str
    timeout_s: float
    connect_timeout_s: float

    @property
    def key(self) -> tuple[object, ...]:
        return ("remote", self.query_url, self.update_url, self.store_url, self.timeout_s, self.connect_timeout_s)

    def open(self) -> RemoteGraphStore:
        return RemoteGraphStore(self.query_url, self.update_url, self.store_url, self.timeout_s,
                                connect_timeout_s=self.connect_timeout_s)

    def prepare(self, store: GraphStore) -> None:
        del store  # nothing per request


class _DeadlineReader:
    """A binary file over an HTTP body that stops at ``deadline`` (for pyoxigraph's streaming parsers)."""

    def __init__(self, chunks: Iterator[bytes], deadline: float) -> None:
        self._chunks = chunks
        self._deadline = deadline
        self._buffer = b""
        self.timed_out = False
        self.tail = b""
        """The last bytes read: where a server that stops a query mid-answer says so."""

    def read(self, size: int = -1) -> bytes:
        if time.monotonic() > self._deadline:
            self.timed_out = True
            raise TimeoutError("the query ran past its time limit")
        while not self._buffer:
            chunk = next(self._chunks, None)
            if chunk is None:
                return b""
            self._buffer = chunk
        if size < 0 or size >= len(self._buffer):
            out, self._buffer = self._buffer, b""
        else:
            out, self._buffer = self._buffer[:size], self._buffer[size:]
        self.tail = (self.tail + out)[-_TAIL_BYTES:]
        return out

    def readable(self) -> bool:
        return True


_TAIL_BYTES = 512


def _stopped_by_the_server(message: str, tail: bytes) -> bool:
    """Whether an error message or the end of a cut answer says that the server stopped the query
    at its own time limit. Fuseki 5.6 answers 503 ``Query timed out`` before the first solution and,
    past it, ends the answer it has begun with ``## Query cancelled due to timeout during execution``."""
    said = (message + tail.decode("utf-8", "replace")).lower()
    return any(words in said for words in ("timeout", "timed out", "cancel"))


def _parse_answer(reader: _DeadlineReader, media_type: str, form: QueryForm) -> object:
    if form.returns_graph:
        rdf_format = ox.RdfFormat.from_media_type(media_type) or ox.RdfFormat.N_TRIPLES
        return (quad.triple for quad in ox.parse(reader, rdf_format))
    results_format = ox.QueryResultsFormat.from_media_type(media_type)
    if results_format is None:
        raise GraphStoreError(f"the SPARQL endpoint answered in {media_type or 'an unnamed format'}, not SPARQL results")
    return ox.parse_query_results(reader, results_format)


def _syntax_error_message(query: str, server_message: str) -> str:
    """Why a query the server refused (400) does not parse: pyoxigraph's parser's message when it
    refuses the query too (``error at LINE:COLUMN: expected ...``, the embedded store's words, which
    the ``/sparql`` endpoint turns into a line, a column and a caret), since each server words its
    own (Fuseki 5.6: ``Encountered ... at line 1, column 57``); else the server's message. Only
    parsed, on an empty in-memory store: nothing is evaluated before the answer is iterated."""
    try:
        ox.Store().query(query)
    except SyntaxError as error:
        return str(error)
    except (RuntimeError, ValueError):
        pass
    return server_message or "the SPARQL endpoint refused the query as malformed (HTTP 400)"


def _chunks(stream: BinaryIO) -> Iterator[bytes]:
    while chunk := stream.read(_UPLOAD_CHUNK_BYTES):
        yield chunk


def _iri(iri: str) -> str:
    try:
        return str(ox.NamedNode(iri))
    except ValueError as error:
        raise ValueError(f"not a valid graph IRI: {iri!r} ({error})") from None
