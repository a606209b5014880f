"""The read-only SPARQL 1.1 Protocol endpoint over the knowledge graph, at ``/sparql``.

Implements the query operation of the SPARQL 1.1 Protocol (W3C Recommendation, 21 March 2013, §2.1):

- ``GET /sparql?query=...`` (§2.1.1), ``POST`` with ``application/x-www-form-urlencoded``
  (§2.1.2) or with an ``application/sparql-query`` body (§2.1.3);
- the dataset is the one the request names with ``default-graph-uri`` and ``named-graph-uri``
  (§2.1.4; they win over the query's own), or the one the query names (FROM, FROM NAMED), each of
  them a graph the caller may read (403 otherwise), or else the graphs the caller may read (those
  of their organisations' scenes, :func:`caller_dataset`): their union as default graph, each of
  them as a named graph; for a platform admin the union of all named graphs;
- the answer is negotiated on ``Accept`` (RFC 9110 §12.5.1): SELECT and ASK as SPARQL Results JSON
  (default), XML, CSV or TSV; CONSTRUCT and DESCRIBE as Turtle (default), N-Triples, RDF/XML or
  JSON-LD (and N3, answered as Turtle, which N3 includes). A media type the Accept header names
  wins; the ``format``, ``output`` and ``results`` parameters some clients send (SPARQLWrapper
  sends all three) are hints, used when the header names none of the offered types (no header,
  ``*/*``, a browser's); a hint that fits no offered type is ignored. An Accept header that names
  only types of the other kind of answer (results for a CONSTRUCT) gets the form's default; one that
  names no SPARQL type at all, with no usable hint, gets 406. ``default-graph-uri=urn:x-rdflib:default``
  alone (rdflib's Dataset names the default graph so) asks for the endpoint's own default graph;
- the query runs in a query worker process (:mod:`campata.stores.graph.query_workers`) with the
  time limit ``settings.sparql_timeout_s`` (a client may ask for less with ``timeout``), the memory
  limit ``settings.sparql_memory_limit_mb`` and at most ``settings.sparql_result_limit`` solutions
  or triples; a query past either limit is stopped with its worker (503). Every answer says
  ``Campata-Result-Limit: N`` and ``Campata-Results-Truncated: true|false``;
- one user has at most ``settings.sparql_queries_per_user`` queries running at once (and never every
  worker): one more gets 429 with ``Retry-After``, the seconds until the first of them must end;
- ``GET /sparql`` without a query returns the SPARQL 1.1 Service Description (§2) in Turtle; a
  browser opening the address (``Accept`` preferring ``text/html``, no ``query`` parameter) gets
  the SPARQL console page of the client build instead (YASGUI, which sends the user's token
  with each query). The page holds no data and needs no token, like the client's other pages;
  every answer from the graph still needs a viewer token.

Refused, with a message saying why: SPARQL Update in any form (the endpoint is read-only; the graph
changes through the platform API); SERVICE clauses (both stores would otherwise send HTTP requests
wherever a client points them, from inside the deployment's network); query text over
:data:`MAX_QUERY_BYTES` (413) or a GET URL over :data:`MAX_URL_QUERY_BYTES` (414); syntax errors (400
saying where: line, column, the text there and what the parser expected); a query past its time
limit (503). Every request needs a viewer token.
"""

from __future__ import annotations

import contextlib
import math
import re
import threading
import time
from collections.abc import Iterator
from dataclasses import dataclass
from typing import Annotated
from urllib.parse import parse_qsl

import mimeparse
import pyoxigraph
from rdflib.plugins.sparql.algebra import translateQuery
from rdflib.plugins.sparql.parser import parseQuery
from fastapi import APIRouter, Depends, HTTPException, Request, status
from fastapi.responses import Response
from fastapi.security import HTTPAuthorizationCredentials
from starlette.concurrency import run_in_threadpool

from campata.api.deps import GraphDep, SettingsDep, User
from campata.api.routes.client import SPARQL_CONSOLE_PAGE, read_page_file
from campata.auth.dependencies import AuthStoreDep, bearer_scheme, current_user, require_role
from campata.auth.roles import Role
from campata.config import Settings
from campata.stores.graph.base import (
    Dataset,
    GraphStore,
    GraphStoreError,
    QueryForm,
    ResultFormat,
    SparqlSyntaxError,
    SparqlTimeoutError,
    SparqlUpdateNotAllowedError,
    has_dataset_clause,
    query_form,
)
from campata.stores.graph.query_workers import (
    QueryCall,
    QueryMemoryError,
    QueryWorkersBusyError,
    shared_query_workers,
)

router = APIRouter(prefix="", tags=["sparql"])

MAX_QUERY_BYTES = 256 * 1024
"""Largest query text accepted in a POST body (413 above)."""
MAX_URL_QUERY_BYTES = 16 * 1024
"""Largest URL query string accepted on GET (414 above: send long queries with POST)."""

TRUNCATED_HEADER = "Campata-Results-Truncated"
LIMIT_HEADER = "Campata-Result-Limit"

# ---- federated queries -------------------------------------------------------------------------

_SERVICE_SCAN = re.compile(
    r"""\#[^\n\r]*                                              # comment
      | <[^<>"{}|^`\\\x00-\x20]*>                                # IRIREF [139]
      | \"\"\"(?:[^"\\]|\\.|"(?!""))*\"\"\" | '''(?:[^'\\]|\\.|'(?!''))*'''   # long strings [158]-[159]
      | "(?:[^"\\\n\r]|\\.)*" | '(?:[^'\\\n\r]|\\.)*'                    # strings [156]-[157]
      | (?P<service>(?<![\w:?$])SERVICE(?![\w:]))                  # the keyword, not a name part
    """,
    re.IGNORECASE | re.VERBOSE | re.DOTALL,
)
_CODEPOINT_ESCAPE = re.compile(r"\\u([0-9A-Fa-f]{4})|\\U([0-9A-Fa-f]{8})")


def uses_service(text: str) -> bool:
    """True when the query text has a SERVICE clause (SPARQL 1.1 Federated Query §3).

    Comments, IRIs and string literals are skipped; ``?service`` and ``ex:SERVICE`` are names, not
    the keyword. The text is also read with codepoint escapes decoded (SPARQL 1.1 Query §19.2), so
    either reading of an escaped keyword is caught. Errs on the side of refusing.

    >>> uses_service("SELECT * { ?s ?p ?o . SERVICE <http://example.org/sparql> { ?s ?p ?o } }")
    True
    >>> uses_service('SELECT ?service { ?service ex:SERVICE "SERVICE" ; <urn:SERVICE> ?o } # SERVICE')
    False
    >>> uses_service(r"SELECT * { \u0053ERVICE <urn:x> {} }")
    True
    """
    decoded = _CODEPOINT_ESCAPE.sub(lambda m: chr(int(m.group(1) or m.group(2), 16)), text)
    return any(match.group("service") for version in {text, decoded} for match in _SERVICE_SCAN.finditer(version))


# ---- content negotiation ------------------------------------------------------------------------


class _Convert:
    """A graph serialisation made here from the store's N-Triples (pyoxigraph's serialisers)."""

    RDF_XML = "application/rdf+xml"
    JSON_LD = "application/ld+json"


_TABULAR_OFFERS: list[tuple[str, ResultFormat | str]] = [
    # Increasing preference (mimeparse breaks ties by the last offer); aliases before canonical types.
    ("text/tab-separated-values", ResultFormat.TSV),
    ("text/csv", ResultFormat.CSV),
    ("application/xml", ResultFormat.XML),
    ("application/sparql-results+xml", ResultFormat.XML),
    ("application/json", ResultFormat.JSON),
    ("application/sparql-results+json", ResultFormat.JSON),
]
_GRAPH_OFFERS: list[tuple[str, ResultFormat | str]] = [
    ("application/json", _Convert.JSON_LD),
    (_Convert.JSON_LD, _Convert.JSON_LD),
    ("application/xml", _Convert.RDF_XML),
    (_Convert.RDF_XML, _Convert.RDF_XML),
    ("text/plain", ResultFormat.NTRIPLES),
    ("application/n-triples", ResultFormat.NTRIPLES),
    ("application/n3", ResultFormat.TURTLE),
    ("text/n3", ResultFormat.TURTLE),
    ("text/rdf+n3", ResultFormat.TURTLE),
    ("application/x-turtle", ResultFormat.TURTLE),
    ("text/turtle", ResultFormat.TURTLE),
]
_HINTS: dict[bool, dict[str, str]] = {
    False: {"json": "application/sparql-results+json", "xml": "application/sparql-results+xml",
            "csv": "text/csv", "tsv": "text/tab-separated-values"},
    True: {"turtle": "text/turtle", "ttl": "text/turtle", "n3": "text/n3", "ntriples": "application/n-triples",
           "nt": "application/n-triples", "n-triples": "application/n-triples", "xml": _Convert.RDF_XML,
           "rdf": _Convert.RDF_XML, "rdfxml": _Convert.RDF_XML, "rdf+xml": _Convert.RDF_XML,
           "json-ld": _Convert.JSON_LD, "jsonld": _Convert.JSON_LD, "json": _Convert.JSON_LD},
}
"""Short names of the ``format`` / ``output`` / ``results`` hints per kind of answer (graph or
not); a full media type is understood too."""
_FORMAT_NAMES = sorted(set(_HINTS[False]) | set(_HINTS[True]))
HINT_PARAMETERS = ("format", "output", "results")


class NotAcceptableError(Exception):
    """No serialisation of this query form matches the client's Accept header (406)."""


def _media_ranges(header: str) -> list[tuple[str, float]]:
    """(type/subtype, q) of each media range of an Accept header (RFC 9110 §12.5.1)."""
    ranges = []
    for part in header.split(","):
        if part.strip():
            kind, subtype, params = mimeparse.parse_media_range(part)
            try:
                q = float(params.get("q", "1"))
            except ValueError:
                q = 1.0
            ranges.append((f"{kind}/{subtype}".lower(), q))
    return ranges


def negotiate(form: QueryForm, accept: str | None, hints: list[str] | tuple[str, ...] = ()) -> ResultFormat | str:
    """The serialisation to answer ``form`` with: a media type the Accept header names (its
    highest quality), else the first usable ``format``/``output``/``results`` hint, else what the
    header's wildcards allow (the default for no header).

    >>> negotiate(QueryForm.SELECT, "text/csv;q=0.9, application/sparql-results+xml")
    <ResultFormat.XML: 'application/sparql-results+xml'>
    >>> negotiate(QueryForm.CONSTRUCT, "application/rdf+xml", ["xml", "xml", "xml"])
    'application/rdf+xml'
    >>> negotiate(QueryForm.ASK, None, ["tsv"]), negotiate(QueryForm.ASK, "*/*", ["nonsense"])
    (<ResultFormat.TSV: 'text/tab-separated-values'>, <ResultFormat.JSON: 'application/sparql-results+json'>)
    """
    offers = _GRAPH_OFFERS if form.returns_graph else _TABULAR_OFFERS
    by_type = dict(offers)
    header = (accept or "").strip() or "*/*"
    try:
        ranges = _media_ranges(header)
    except (mimeparse.MimeTypeParseException, ValueError):
        raise NotAcceptableError(f"the Accept header {header!r} is not a list of media ranges") from None
    named = {media: q for media, q in ranges if "*" not in media and media in by_type}
    wanted = [m for m, _ in offers if named.get(m, 0) > 0]
    if wanted:
        return by_type[max(wanted, key=lambda m: (named[m], [o for o, _ in offers].index(m)))]
    for hint in hints:
        key = hint.strip().lower()
        media = _HINTS[form.returns_graph].get(key, key)
        if media in by_type:
            return by_type[media]
    best = mimeparse.best_match([media for media, _ in offers], header)
    other = dict(_TABULAR_OFFERS if form.returns_graph else _GRAPH_OFFERS)
    if not best and ranges and all(media in other for media, _ in ranges):
        # A client that asks every query for one kind of answer (rdflib's SPARQLStore asks a
        # CONSTRUCT for SPARQL results JSON) gets the form's default, labelled, rather than a 406:
        # RFC 9110 §12.5.1 lets a server disregard Accept; the client reads the Content-Type.
        return offers[-1][1]
    if not best:
        canonical = sorted({str(getattr(f, "value", f)) for _, f in offers})
        raise NotAcceptableError(
            f"cannot answer a {form.value} query as {header!r}; available: " + ", ".join(canonical)
        )
    return by_type[best]


def answer_media_type(result_format: ResultFormat | str, accept: str | None) -> str:
    """The Content-Type of an answer: N3 when the client asked for N3 and got Turtle (which is N3)."""
    if result_format is ResultFormat.TURTLE and accept:
        asked = {media for media, q in _media_ranges(accept) if q > 0}
        for n3 in ("text/n3", "application/n3", "text/rdf+n3"):
            if n3 in asked and "text/turtle" not in asked:
                return n3
    return str(getattr(result_format, "value", result_format))


# ---- syntax errors in words ----------------------------------------------------------------------

_OXIGRAPH_POSITION = re.compile(r"error at (\d+):(\d+)(?:-\d+:\d+)?: (.*)", re.DOTALL)
_TOKEN_WORDS = {"[_]": "'[]' (a blank node)"}
_MAX_EXPECTED_CHARS = 160


def _rdflib_position(query: str) -> tuple[int, int] | None:
    """Where rdflib's SPARQL grammar (pyparsing) stops: the start of the clause that does not
    parse, a better place to show than pyoxigraph's, which is where its parser gave up."""
    if len(query) > 64 * 1024:
        return None
    from pyparsing import ParseBaseException
    from rdflib.plugins.sparql.parser import parseQuery

    try:
        parseQuery(query)
    except ParseBaseException as error:
        return error.lineno, error.col
    except Exception:  # noqa: BLE001 - a second opinion only; pyoxigraph's message stands
        return None
    return None


def _without_prefix(message: str, prefix_chars: int) -> str:
    """The parser's message with line-1 columns counted without a prefix added to the query."""
    def shift(match: re.Match) -> str:
        column = int(match.group(2)) - prefix_chars if match.group(1) == "1" else int(match.group(2))
        return f"error at {match.group(1)}:{max(column, 1)}"

    return re.sub(r"error at (\d+):(\d+)", shift, message, count=1)


def describe_syntax_error(query: str, message: str) -> str:
    """A syntax error in words: the line and column, the text found there, what the parser
    expected (when it says so briefly), and the line with a caret under the place.

    >>> print(describe_syntax_error("SELECT ?x WHERE {\\n  FILTER(?x > ) }", "error at 2:17: expected one of STR, [_]"))
    SPARQL syntax error at line 2, column 3, at 'FILTER(?x > ) }': this does not parse; the parser expected one of STR, '[]' (a blank node)
        FILTER(?x > ) }
        ^
    """
    match = _OXIGRAPH_POSITION.search(message)
    if not match:
        return f"SPARQL syntax error: {message}"
    line_no, column, expected = int(match.group(1)), int(match.group(2)), match.group(3).strip()
    place = _rdflib_position(query)
    if place is not None and place <= (line_no, column):
        line_no, column = place
    for token, words in _TOKEN_WORDS.items():
        expected = expected.replace(token, words)
    lines = query.splitlines() or [""]
    line = lines[line_no - 1] if 0 < line_no <= len(lines) else ""
    found = line[column - 1:].strip()[:30]
    where = f", at {found!r}" if found else ", at the end of the line" if line_no < len(lines) else ", at the end of the query"
    said = f"; the parser {expected}" if len(expected) <= _MAX_EXPECTED_CHARS and "\\u{" not in expected else ""
    return (f"SPARQL syntax error at line {line_no}, column {column}{where}: this does not parse{said}\n"
            f"  {line}\n  {' ' * (column - 1)}^")


# ---- the request --------------------------------------------------------------------------------


@dataclass(frozen=True)
class ProtocolRequest:
    """A query operation as the protocol carries it, whatever the HTTP binding."""

    query: str | None
    params: list[tuple[str, str]]

    def first(self, name: str) -> str | None:
        return next((value for key, value in self.params if key == name), None)

    def has(self, name: str) -> bool:
        return any(key == name for key, _ in self.params)


RDFLIB_DEFAULT_GRAPH = "urn:x-rdflib:default"
"""The IRI rdflib's Dataset gives its default graph, and sends as default-graph-uri."""


def requested_dataset(protocol: ProtocolRequest) -> Dataset | None:
    """The dataset the request names with ``default-graph-uri`` and ``named-graph-uri`` (SPARQL 1.1
    Protocol §2.1.4), or None; 400 for a value that is not an absolute IRI."""
    defaults = [v for k, v in protocol.params if k == "default-graph-uri"]
    named = [v for k, v in protocol.params if k == "named-graph-uri"]
    if not defaults and not named:
        return None
    if not named and set(defaults) == {RDFLIB_DEFAULT_GRAPH}:
        return None  # rdflib's Dataset asking for the default graph: the endpoint's own
    for value in defaults + named:
        try:
            pyoxigraph.NamedNode(value)
        except ValueError:
            raise _bad_request(f"default-graph-uri and named-graph-uri take graph IRIs; {value!r} is not one") from None
        if ":" not in value:
            raise _bad_request(f"default-graph-uri and named-graph-uri take absolute IRIs; {value!r} is relative")
    return Dataset(tuple(dict.fromkeys(defaults)), tuple(dict.fromkeys(named)))


def readable_graphs(graph: GraphStore, user: User) -> set[str]:
    """The named graphs ``user`` may read (:func:`campata.services.access.readable_graphs`: those
    of their organisations' scenes; every graph for a platform admin)."""
    from campata.services import access  # the organisations' scenes and their models

    return access.readable_graphs(graph, user)


def query_dataset_clause(text: str) -> Dataset | None:
    """The dataset a query names with its own ``FROM`` and ``FROM NAMED`` (SPARQL 1.1 Query §13.2),
    IRIs resolved against its prologue; None when it names none. 400 when the clauses cannot be read.

    >>> query_dataset_clause("PREFIX ex: <http://ex/> SELECT * FROM ex:a FROM NAMED <http://b> WHERE { ?s ?p ?o }")
    Dataset(default_graphs=('http://ex/a',), named_graphs=('http://b',))
    >>> query_dataset_clause("SELECT * WHERE { ?s <http://ex/from> ?o }") is None
    True
    """
    if not has_dataset_clause(text):
        return None
    try:
        clauses = translateQuery(parseQuery(text)).algebra.get("datasetClause") or []
    except Exception as error:  # rdflib's parser: pyparsing and its own errors
        raise _bad_request(f"the query's FROM and FROM NAMED clauses could not be read: {error}") from None
    defaults = tuple(dict.fromkeys(str(c["default"]) for c in clauses if "default" in c))
    named = tuple(dict.fromkeys(str(c["named"]) for c in clauses if "named" in c))
    return Dataset(defaults, named) if defaults or named else None


def caller_dataset(graph: GraphStore, user: User, requested: Dataset | None, text: str) -> Dataset | None:
    """The dataset a query of ``user`` runs over; None: the store's own (the union of every graph).

    The dataset the request names (``default-graph-uri``, ``named-graph-uri``), else the one the
    query names (FROM, FROM NAMED), else every graph the caller may read, as default graph (their
    union) and as named graphs. So ``GRAPH ?g``, property paths and FROM reach only readable graphs.
    A named graph the caller may not read is 403 (one the store does not have is an empty graph, as
    the W3C protocol tests expect). A platform admin asking for no dataset gets the store's own."""
    readable = readable_graphs(graph, user)
    named = requested if requested is not None else query_dataset_clause(text)
    if named is not None:
        existing = set(graph.named_graphs())
        refused = [g for g in (*named.default_graphs, *named.named_graphs) if g in existing and g not in readable]
        if refused:
            raise HTTPException(
                status.HTTP_403_FORBIDDEN,
                detail=f"the graph <{refused[0]}> is not one you may read; list those you may with "
                "SELECT DISTINCT ?g WHERE { GRAPH ?g { } }",
            )
        return named
    if user.platform_admin:
        return None
    graphs = tuple(sorted(readable))
    return Dataset(graphs, graphs)


def _read_only_refusal(what: str) -> str:
    return (
        f"{what} is refused: this SPARQL endpoint is read-only; the knowledge graph changes through "
        "the platform API (scenes, models and images under /api)"
    )


def _bad_request(detail: str) -> HTTPException:
    return HTTPException(status.HTTP_400_BAD_REQUEST, detail=detail)


async def _read_body(request: Request) -> bytes:
    """The request body, refused with 413 as soon as it passes MAX_QUERY_BYTES."""
    declared = request.headers.get("content-length")
    if declared is not None and declared.isdigit() and int(declared) > MAX_QUERY_BYTES:
        raise HTTPException(
            status.HTTP_413_CONTENT_TOO_LARGE,
            detail=f"the request body is {int(declared)} bytes; queries are limited to {MAX_QUERY_BYTES} bytes",
        )
    chunks: list[bytes] = []
    size = 0
    async for chunk in request.stream():
        size += len(chunk)
        if size > MAX_QUERY_BYTES:
            raise HTTPException(
                status.HTTP_413_CONTENT_TOO_LARGE,
                detail=f"the request body passes the limit of {MAX_QUERY_BYTES} bytes for a query",
            )
        chunks.append(chunk)
    return b"".join(chunks)


def _decode(raw: bytes) -> str:
    try:
        return raw.decode("utf-8")
    except UnicodeDecodeError:
        raise _bad_request("the query must be UTF-8 text (SPARQL 1.1 Query §19.1)") from None


_ONE_QUERY = "send exactly one query: one 'query' parameter or one query body (SPARQL 1.1 Protocol §2.1.4)"


def _one_query(params: list[tuple[str, str]]) -> str | None:
    """The text of the one ``query`` parameter, None without one; 400 for more than one."""
    texts = [value for key, value in params if key == "query"]
    if len(texts) > 1:
        raise _bad_request(_ONE_QUERY)
    return texts[0] if texts else None


async def _protocol_request(request: Request) -> ProtocolRequest:
    url_params = parse_qsl(request.url.query, keep_blank_values=True)
    if request.method == "GET":
        if len(request.url.query.encode()) > MAX_URL_QUERY_BYTES:
            raise HTTPException(
                status.HTTP_414_URI_TOO_LONG,
                detail=f"the URL query is over {MAX_URL_QUERY_BYTES} bytes: send long queries with POST",
            )
        return ProtocolRequest(query=_one_query(url_params), params=url_params)

    media_type = request.headers.get("content-type", "").split(";")[0].strip().lower()
    if media_type == "application/sparql-update":
        raise HTTPException(
            status.HTTP_415_UNSUPPORTED_MEDIA_TYPE, detail=_read_only_refusal("SPARQL Update")
        )
    if media_type == "application/x-www-form-urlencoded":
        form = parse_qsl(_decode(await _read_body(request)), keep_blank_values=True)
        params = url_params + form
        if _one_query(url_params) is not None:
            raise _bad_request(_ONE_QUERY)
        return ProtocolRequest(query=_one_query(form), params=params)
    if media_type == "application/sparql-query":
        if _one_query(url_params) is not None:
            raise _bad_request(_ONE_QUERY)
        return ProtocolRequest(query=_decode(await _read_body(request)), params=url_params)
    raise HTTPException(
        status.HTTP_415_UNSUPPORTED_MEDIA_TYPE,
        detail="POST a query as application/sparql-query or as application/x-www-form-urlencoded "
        f"with a 'query' field (SPARQL 1.1 Protocol §2.1.2-2.1.3), not {media_type or 'an untyped body'}",
    )


# ---- the console page for browsers ------------------------------------------------------------

_CONSOLE_OFFERS = ["text/html", "text/turtle"]
"""The two answers of ``GET /sparql`` without a query; on a tie (``*/*``, no Accept) the service
description wins (mimeparse breaks ties by the last offer), so SPARQL clients are unaffected."""


def console_requested(request: Request) -> bool:
    """A browser opening ``/sparql``: GET, no ``query`` parameter (the console's own parameters,
    such as ``element``, may be there), and an Accept header that prefers HTML to Turtle.

    >>> from starlette.requests import Request
    >>> def req(accept, qs=b""):
    ...     return Request({"type": "http", "method": "GET", "path": "/sparql", "query_string": qs,
    ...                     "headers": [(b"accept", accept.encode())] if accept else []})
    >>> console_requested(req("text/html,application/xhtml+xml,application/xml;q=0.9,*/*;q=0.8"))
    True
    >>> console_requested(req("")), console_requested(req("*/*")), console_requested(req("text/turtle"))
    (False, False, False)
    >>> console_requested(req("text/html", b"query=ASK%7B%7D")), console_requested(req("text/html", b"element=2O2Fr"))
    (False, True)
    """
    if request.method not in ("GET", "HEAD") or "query" in request.query_params:
        return False
    accept = request.headers.get("accept", "").strip()
    if not accept:
        return False
    try:
        return mimeparse.best_match(_CONSOLE_OFFERS, accept) == "text/html"
    except mimeparse.MimeTypeParseException:
        return False


_viewer = require_role(Role.VIEWER)


async def sparql_reader(
    request: Request,
    credentials: Annotated[HTTPAuthorizationCredentials | None, Depends(bearer_scheme)],
    auth: AuthStoreDep,
) -> User | None:
    """The calling viewer (401/403 as for every protected route), or None for a browser asking
    for the console page, which holds no data. The token is checked before any body is read."""
    if console_requested(request):
        return None
    return await _viewer(current_user(request, credentials, auth))


sparql_reader.required_role = Role.VIEWER  # type: ignore[attr-defined]  # read by the access audit
SparqlReader = Annotated[User | None, Depends(sparql_reader)]


# ---- answers ------------------------------------------------------------------------------------


def _service_description(endpoint: str) -> bytes:
    """SPARQL 1.1 Service Description (W3C Recommendation 2013, §3) of this endpoint, in Turtle."""
    formats = [
        "SPARQL_Results_JSON", "SPARQL_Results_XML", "SPARQL_Results_CSV", "SPARQL_Results_TSV",
        "Turtle", "N-Triples", "RDF_XML", "JSON-LD",
    ]  # fmt: skip
    result_formats = ",\n        ".join(f"<http://www.w3.org/ns/formats/{name}>" for name in formats)
    return f"""@prefix sd: <http://www.w3.org/ns/sparql-service-description#> .

[] a sd:Service ;
    sd:endpoint <{endpoint}> ;
    sd:supportedLanguage sd:SPARQL11Query ;
    sd:feature sd:UnionDefaultGraph ;
    sd:resultFormat
        {result_formats} .
""".encode()


def _timeout_s(settings: Settings, asked: str | None) -> float:
    if asked is None or asked == "":
        return settings.sparql_timeout_s
    try:
        value = float(asked)
    except ValueError:
        raise _bad_request(f"timeout must be a number of seconds, not {asked!r}") from None
    if not value > 0:
        raise _bad_request("timeout must be a positive number of seconds")
    return min(value, settings.sparql_timeout_s)


def _convert_graph(ntriples: bytes, media_type: str) -> bytes:
    target = pyoxigraph.RdfFormat.from_media_type(media_type)
    triples = pyoxigraph.parse(ntriples, format=pyoxigraph.RdfFormat.N_TRIPLES)
    return pyoxigraph.serialize(triples, format=target)


class RunningQueries:
    """The ``/sparql`` queries running now, per user, with the time each must end by."""

    def __init__(self) -> None:
        self._lock = threading.Lock()
        self._deadlines: dict[int, list[float]] = {}

    @contextlib.contextmanager
    def slot(self, user: User, per_user: int, timeout_s: float) -> Iterator[None]:
        """Count a query of ``user`` while the context lasts; 429 when ``per_user`` already run."""
        now = time.monotonic()
        with self._lock:
            running = self._deadlines.setdefault(user.id, [])
            if len(running) >= per_user:
                retry_s = max(1, math.ceil(min(running) - now))
                raise HTTPException(
                    status.HTTP_429_TOO_MANY_REQUESTS,
                    detail=f"you have {len(running)} queries running, the most one user may run at once; "
                    "wait for one to end",
                    headers={"Retry-After": str(retry_s)},
                )
            deadline = now + timeout_s
            running.append(deadline)
        try:
            yield
        finally:
            with self._lock:
                running.remove(deadline)
                if not running:
                    self._deadlines.pop(user.id, None)


def _running_queries(request: Request) -> RunningQueries:
    state = request.app.state
    if not hasattr(state, "sparql_running_queries"):
        state.sparql_running_queries = RunningQueries()
    return state.sparql_running_queries


def queries_per_user(settings: Settings) -> int:
    """How many queries one user may run at once: the setting, but never every worker.

    >>> queries_per_user(Settings(_env_file=None, sparql_workers=4, sparql_queries_per_user=8))
    3
    """
    return max(1, min(settings.sparql_queries_per_user, settings.sparql_workers - 1))


def _run(graph: GraphStore, text: str, result_format: ResultFormat | str, timeout_s: float, settings: Settings,
         dataset: Dataset | None = None):
    """Run the query in a query worker over what the store holds now."""
    store_format = result_format if isinstance(result_format, ResultFormat) else ResultFormat.NTRIPLES
    call = QueryCall(text, store_format, limit=settings.sparql_result_limit, dataset=dataset)
    workers = shared_query_workers(settings.sparql_workers)
    with graph.worker_reader() as reader:
        result = workers.run(reader, call, timeout_s=timeout_s, memory_limit_mb=settings.sparql_memory_limit_mb)
    return result, result_format.value if isinstance(result_format, ResultFormat) else result_format


_OPENAPI_PARAMETERS = [
    {"name": "query", "in": "query", "schema": {"type": "string"},
     "description": "SPARQL 1.1 query text (GET; on POST it may also be a form field or the body)"},
    {"name": "default-graph-uri", "in": "query", "schema": {"type": "array", "items": {"type": "string"}},
     "description": "Graphs merged into the default graph (SPARQL 1.1 Protocol §2.1.4); they replace FROM"},
    {"name": "named-graph-uri", "in": "query", "schema": {"type": "array", "items": {"type": "string"}},
     "description": "Named graphs of the dataset (SPARQL 1.1 Protocol §2.1.4); they replace FROM NAMED"},
    {"name": "format", "in": "query", "schema": {"type": "string", "enum": _FORMAT_NAMES},
     "description": "Result format hint, used when Accept names no offered type (also 'output', 'results')"},
    {"name": "timeout", "in": "query", "schema": {"type": "number", "exclusiveMinimum": 0},
     "description": "Seconds; at most the endpoint's own limit"},
]  # fmt: skip
_OPENAPI_BODY = {
    "required": False,
    "content": {
        "application/sparql-query": {"schema": {"type": "string"}},
        "application/x-www-form-urlencoded": {
            "schema": {"type": "object", "properties": {"query": {"type": "string"}}, "required": ["query"]}
        },
    },
}


_OPENAPI_RESPONSES = {
    200: {"description": "The query answer in the negotiated format"},
    400: {"description": "Syntax error (with line and column), update, federated query, or a bad graph IRI"},
    403: {"description": "A default-graph-uri or named-graph-uri names a graph the caller may not read"},
    406: {"description": "No acceptable serialisation for this query form"},
    413: {"description": "Query body too large"},
    414: {"description": "GET URL too long"},
    415: {"description": "Unsupported request body (SPARQL Update included)"},
    429: {"description": "The caller already runs as many queries as one user may (Retry-After says when to retry)"},
    503: {"description": "Query time or memory limit reached, every query worker busy, or graph store unavailable"},
}
_SUMMARY = "SPARQL 1.1 query endpoint (read-only)"


@router.get("/sparql", summary=_SUMMARY, responses=_OPENAPI_RESPONSES,
            openapi_extra={"parameters": _OPENAPI_PARAMETERS})  # fmt: skip
@router.post("/sparql", summary=_SUMMARY, responses=_OPENAPI_RESPONSES,
             openapi_extra={"parameters": _OPENAPI_PARAMETERS, "requestBody": _OPENAPI_BODY})  # fmt: skip
async def read_sparql(request: Request, user: SparqlReader, graph: GraphDep, settings: SettingsDep) -> Response:
    """Run a SPARQL 1.1 query (SELECT, ASK, CONSTRUCT, DESCRIBE) over the union of all named graphs.
    A browser opening the address without a query gets the SPARQL console page."""
    if user is None:
        return read_page_file(request, settings, SPARQL_CONSOLE_PAGE, {"Vary": "Accept"})
    protocol = await _protocol_request(request)
    if protocol.has("update") or protocol.has("using-graph-uri") or protocol.has("using-named-graph-uri"):
        raise _bad_request(_read_only_refusal("SPARQL Update"))
    if protocol.query is None:
        if request.method == "GET" and not protocol.params:
            return Response(
                _service_description(str(request.url)),
                media_type="text/turtle",
                headers={"Vary": "Accept"},
            )
        raise _bad_request("no query: pass the SPARQL text as the 'query' parameter (SPARQL 1.1 Protocol §2.1)")
    dataset = requested_dataset(protocol)
    text = protocol.query
    if len(text.encode()) > MAX_QUERY_BYTES:
        raise HTTPException(
            status.HTTP_413_CONTENT_TOO_LARGE, detail=f"queries are limited to {MAX_QUERY_BYTES} bytes"
        )
    try:
        form = query_form(text)
    except SparqlUpdateNotAllowedError as error:
        raise _bad_request(f"{error}; {_read_only_refusal('SPARQL Update')}") from None
    except SparqlSyntaxError as error:
        raise _bad_request(f"SPARQL syntax error: {error}") from None
    if uses_service(text):
        raise _bad_request(
            "SERVICE (a federated query, SPARQL 1.1 Federated Query) is refused: this endpoint answers "
            "from the platform's knowledge graph only and makes no requests to other servers"
        )
    accept = request.headers.get("accept")
    hints = [value for key, value in protocol.params if key in HINT_PARAMETERS]
    try:
        result_format = negotiate(form, accept, hints)
    except NotAcceptableError as error:
        raise HTTPException(status.HTTP_406_NOT_ACCEPTABLE, detail=str(error)) from None
    timeout_s = _timeout_s(settings, protocol.first("timeout"))
    limit = settings.sparql_result_limit
    # Relative IRIs resolve against the endpoint's address (SPARQL 1.1 Query §4.1.1.1 lets the
    # service choose the base); a BASE of the query's own comes after it and wins.
    base = f"BASE <{request.url.replace(query='')}> "
    dataset = await run_in_threadpool(caller_dataset, graph, user, dataset, base + text)

    try:
        with _running_queries(request).slot(user, queries_per_user(settings), timeout_s):
            result, media_type = await run_in_threadpool(_run, graph, base + text, result_format, timeout_s, settings,
                                                         dataset)
        body = result.body
        if not isinstance(result_format, ResultFormat):
            body = await run_in_threadpool(_convert_graph, body, media_type)
        media_type = answer_media_type(result_format, accept)
    except SparqlSyntaxError as error:
        raise _bad_request(describe_syntax_error(text, _without_prefix(str(error), len(base)))) from None
    except QueryWorkersBusyError:
        raise HTTPException(
            status.HTTP_503_SERVICE_UNAVAILABLE,
            detail=f"every query worker stayed busy for the query's time limit of {timeout_s:g} s; try again shortly",
            headers={"Retry-After": "5"},
        ) from None
    except QueryMemoryError as error:
        raise HTTPException(
            status.HTTP_503_SERVICE_UNAVAILABLE, detail=f"{error}: narrow it or add a LIMIT"
        ) from None
    except SparqlTimeoutError:
        raise HTTPException(
            status.HTTP_503_SERVICE_UNAVAILABLE,
            detail=f"the query ran past the time limit of {timeout_s:g} s: narrow it or add a LIMIT",
        ) from None
    except GraphStoreError:
        raise HTTPException(
            status.HTTP_503_SERVICE_UNAVAILABLE,
            detail="the graph store is unavailable; try again shortly",
            headers={"Retry-After": "5"},
        ) from None

    headers = {
        "Vary": "Accept",
        LIMIT_HEADER: str(limit),
        TRUNCATED_HEADER: "true" if result.truncated else "false",
    }
    if media_type.startswith("text/") and "charset" not in media_type:
        media_type += "; charset=utf-8"
    return Response(body, media_type=media_type, headers=headers)
