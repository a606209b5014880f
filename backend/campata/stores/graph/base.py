"""The graph store interface: the knowledge graph as named graphs behind SPARQL 1.1.

Two implementations share it: :mod:`campata.stores.graph.embedded` (pyoxigraph in this process, the
default) and :mod:`campata.stores.graph.remote` (any SPARQL 1.1 Query/Update/Graph Store endpoint,
tested against ``oxigraph serve``). Services talk to this interface only.

Conventions: the default graph of a query is the union of all named graphs; every write goes to a
named graph (one per model, one per scene, see DESIGN.md).
"""

from __future__ import annotations

import contextlib
import re
from abc import ABC, abstractmethod
from dataclasses import dataclass
from enum import Enum
from pathlib import Path
from typing import TYPE_CHECKING, BinaryIO

if TYPE_CHECKING:
    from .query_workers import WorkerReader


class GraphStoreError(Exception):
    """The store failed or is unreachable (maps to 503: retryable)."""


class GraphStoreLockedError(GraphStoreError):
    """The embedded store is held by another process (one process at a time may open it: the
    running ``campata serve``, typically)."""


class SparqlSyntaxError(ValueError):
    """The query or update text is not valid SPARQL 1.1 (maps to 400)."""


class SparqlUpdateNotAllowedError(SparqlSyntaxError):
    """A SPARQL Update was sent where only a query is accepted (maps to 400 at ``/sparql``)."""


class SparqlServiceNotAllowedError(SparqlSyntaxError):
    """A query asks for a federated ``SERVICE`` call, or an update for ``LOAD``, which the stores
    refuse (maps to 400): either would make the platform fetch whatever URL the text names."""


class RdfSyntaxError(ValueError):
    """The RDF given to :meth:`GraphStore.replace_graph` is not valid in its format (maps to 400)."""


class ResultFormatError(ValueError):
    """The requested result format does not fit the query form, e.g. CSV for a CONSTRUCT (maps to 406)."""


class SparqlTimeoutError(Exception):
    """The query ran past its time limit (maps to 503 with Retry-After, or 408/504 at the endpoint)."""


class QueryForm(str, Enum):
    SELECT = "SELECT"
    ASK = "ASK"
    CONSTRUCT = "CONSTRUCT"
    DESCRIBE = "DESCRIBE"

    @property
    def returns_graph(self) -> bool:
        """CONSTRUCT and DESCRIBE answer with RDF triples, SELECT and ASK with solutions/a boolean."""
        return self in (QueryForm.CONSTRUCT, QueryForm.DESCRIBE)


class ResultFormat(str, Enum):
    """Serialisations the store can produce; values are media types.

    SELECT and ASK answer in JSON, XML, CSV or TSV; CONSTRUCT and DESCRIBE in Turtle or N-Triples.
    """

    JSON = "application/sparql-results+json"
    XML = "application/sparql-results+xml"
    CSV = "text/csv"
    TSV = "text/tab-separated-values"
    TURTLE = "text/turtle"
    NTRIPLES = "application/n-triples"

    @property
    def is_graph_format(self) -> bool:
        """True for the RDF formats used by CONSTRUCT and DESCRIBE."""
        return self in (ResultFormat.TURTLE, ResultFormat.NTRIPLES)

    @staticmethod
    def fits(form: QueryForm, result_format: ResultFormat) -> bool:
        """Whether ``result_format`` can carry the answer of a query of ``form``.

        >>> ResultFormat.fits(QueryForm.SELECT, ResultFormat.CSV), ResultFormat.fits(QueryForm.CONSTRUCT, ResultFormat.CSV)
        (True, False)
        """
        return result_format.is_graph_format == form.returns_graph


class RdfFormat(str, Enum):
    """Serialisations accepted for loading a graph; values are media types."""

    NTRIPLES = "application/n-triples"
    TURTLE = "text/turtle"


@dataclass(frozen=True)
class SerializedResult:
    """A query answer already serialised: ``body`` in ``media_type``, ``truncated`` if the row limit cut it."""

    form: QueryForm
    body: bytes
    media_type: str
    truncated: bool = False
    """True when the answer had more than ``limit`` solutions (or triples) and only the first
    ``limit`` are in ``body``. The SPARQL result formats have no field for it: the endpoint passes it
    on as a response header."""


@dataclass(frozen=True)
class Dataset:
    """An RDF dataset named by IRIs (SPARQL 1.1 Query §13.2): the graphs merged into the default
    graph and the named graphs that ``GRAPH`` may visit. Either may be empty."""

    default_graphs: tuple[str, ...] = ()
    named_graphs: tuple[str, ...] = ()


Row = dict[str, "str | int | float | bool | None"]
"""One SELECT solution: variable name -> Python value (IRIs and untyped literals as ``str``,
xsd numbers/booleans converted, unbound as ``None``)."""


class GraphStore(ABC):
    """A SPARQL 1.1 graph store with named graphs."""

    @abstractmethod
    def query(
        self,
        query: str,
        result_format: ResultFormat,
        *,
        timeout_s: float | None = None,
        limit: int | None = None,
        dataset: Dataset | None = None,
    ) -> SerializedResult:
        """Run a read-only query and serialise its answer.

        The default graph is the union of all named graphs, unless ``dataset`` names the graphs
        (the protocol's ``default-graph-uri`` and ``named-graph-uri``, which replace any FROM and
        FROM NAMED of the query, SPARQL 1.1 Protocol §2.1.4). At most ``limit`` solutions (SELECT) or
        triples (CONSTRUCT, DESCRIBE) are kept; when the answer had more, ``truncated`` is True.
        Raises SparqlSyntaxError for bad text, SparqlUpdateNotAllowedError (a SparqlSyntaxError)
        for an update, ResultFormatError when ``result_format`` does not fit the query form (use
        :func:`query_form` to choose first), SparqlTimeoutError past ``timeout_s`` seconds (the
        caller gets it on time; how soon evaluation itself stops is per implementation, see
        :mod:`.embedded` and :mod:`.remote`), GraphStoreError when the store fails."""

    @abstractmethod
    def select(self, query: str, *, timeout_s: float | None = None) -> list[Row]:
        """Run a SELECT for internal use and return its rows as Python values (see :data:`Row`)."""

    @abstractmethod
    def ask(self, query: str, *, timeout_s: float | None = None) -> bool:
        """Run an ASK for internal use."""

    @abstractmethod
    def update(self, update: str) -> None:
        """Run a SPARQL 1.1 Update (INSERT DATA, DELETE WHERE, ...)."""

    @abstractmethod
    def replace_graph(self, graph_iri: str, data: Path | BinaryIO, rdf_format: RdfFormat) -> None:
        """Replace the named graph with the given RDF (bulk loader where available).
        All-or-nothing: a failure leaves the previous content of the graph in place. Raises
        RdfSyntaxError for invalid RDF, GraphStoreError when the store fails."""

    @abstractmethod
    def drop_graph(self, graph_iri: str) -> None:
        """Remove a named graph; no error when it does not exist."""

    @abstractmethod
    def dump_graph(self, graph_iri: str, path: Path) -> None:
        """Write the named graph to ``path`` as N-Triples, streamed (for backups)."""

    @abstractmethod
    def named_graphs(self) -> list[str]:
        """IRIs of all named graphs."""

    @abstractmethod
    def triple_count(self, graph_iri: str | None = None) -> int:
        """Triples in one named graph, or in the whole store when ``graph_iri`` is None."""

    @abstractmethod
    def worker_reader(self) -> contextlib.AbstractContextManager[WorkerReader]:
        """What a query worker process opens to read this store as it is now (see
        :mod:`.query_workers`), valid until the context ends."""

    def ping(self) -> None:
        """Raise GraphStoreError when the store cannot answer a query."""
        self.ask("ASK { }")

    def close(self) -> None:  # noqa: B027 - optional hook
        """Release files and connections."""

    def __enter__(self) -> GraphStore:
        return self

    def __exit__(self, *exc_info: object) -> None:
        self.close()


_UPDATE_KEYWORDS = frozenset({"INSERT", "DELETE", "LOAD", "CLEAR", "CREATE", "DROP", "COPY", "MOVE", "ADD", "WITH"})
# SPARQL 1.1 Query §19.8 grammar, rules [4] Prologue, [5] BaseDecl, [6] PrefixDecl; comments per §19.6.
_PROLOGUE = re.compile(
    r"(?:\s+|\#[^\n]*|BASE\s*<[^>]*>|PREFIX\s+[^\s:]*:\s*<[^>]*>)*",
    re.IGNORECASE,
)
_KEYWORD = re.compile(r"[A-Za-z]+")


def query_form(text: str) -> QueryForm:
    """The form of a SPARQL request, read from the first keyword after its prologue.

    Raises :class:`SparqlUpdateNotAllowedError` for a SPARQL Update and :class:`SparqlSyntaxError`
    when the text starts with neither. It reads no further than the first keyword: the full syntax
    check is the store's.

    >>> query_form("PREFIX bot: <https://w3id.org/bot#>  # topology\\nselect * WHERE { ?s ?p ?o }")
    <QueryForm.SELECT: 'SELECT'>
    >>> query_form("PREFIX : <http://example.org/> INSERT DATA { :a :b :c }")
    Traceback (most recent call last):
    ...
    campata.stores.graph.base.SparqlUpdateNotAllowedError: this is a SPARQL Update (INSERT); only queries (SELECT, ASK, CONSTRUCT, DESCRIBE) are accepted here
    """
    rest = text[_PROLOGUE.match(text).end() :]  # type: ignore[union-attr]  # the pattern matches ""
    word_match = _KEYWORD.match(rest)
    word = word_match.group(0).upper() if word_match else ""
    if word in QueryForm.__members__:
        return QueryForm(word)
    if word in _UPDATE_KEYWORDS:
        raise SparqlUpdateNotAllowedError(
            f"this is a SPARQL Update ({word}); only queries (SELECT, ASK, CONSTRUCT, DESCRIBE) are accepted here"
        )
    found = repr(rest[:20]) if rest.strip() else "nothing"
    raise SparqlSyntaxError(f"not a SPARQL query: expected SELECT, ASK, CONSTRUCT or DESCRIBE, found {found}")


# Strings, IRIs and comments, skipped when looking for keywords (SPARQL 1.1 Query §19.8, rules
# [139] IRIREF, [156]-[159] string literals; comments per §19.6).
_LEXICAL_SKIP = re.compile(
    r'"""(?:[^"\\]|\\.|"(?!""))*"""'
    r"|'''(?:[^'\\]|\\.|'(?!''))*'''"
    r'|"(?:[^"\\\n]|\\.)*"'
    r"|'(?:[^'\\\n]|\\.)*'"
    r'|<[^<>"{}|^`\\\s]*>'
    r"|\#[^\n]*",
    re.DOTALL,
)
_BRACE_OR_FROM = re.compile(r"[{}]|(?<![?$:\w])FROM(?![\w:])", re.IGNORECASE)
_SERVICE = re.compile(r"(?<![?$:\w])SERVICE(?![\w:])", re.IGNORECASE)
_LOAD = re.compile(r"(?<![?$:\w])LOAD(?![\w:])", re.IGNORECASE)


def has_dataset_clause(text: str) -> bool:
    """Whether a query names its own dataset with ``FROM`` or ``FROM NAMED`` (§13.2).

    Dataset clauses stand outside every group (sub-queries cannot have one), so this looks for the
    keyword at brace depth 0, outside strings, IRIs and comments.

    >>> has_dataset_clause("SELECT * FROM <https://campata.example/graph/model/1> WHERE { ?s ?p ?o }")
    True
    >>> has_dataset_clause('SELECT ?from WHERE { ?s <http://example.org/from#x> "FROM <x>" . ?s ?p ?from }  # FROM')
    False
    """
    stripped = _LEXICAL_SKIP.sub(" ", text)
    depth = 0
    for match in _BRACE_OR_FROM.finditer(stripped):
        token = match.group(0)
        if token == "{":
            depth += 1
        elif token == "}":
            depth -= 1
        elif depth == 0:
            return True
    return False


def refuse_service(text: str) -> None:
    """Raise :class:`SparqlServiceNotAllowedError` when a query contains a ``SERVICE`` clause
    (SPARQL 1.1 Federated Query), anywhere outside strings, IRIs and comments.

    >>> refuse_service('SELECT ?service WHERE { ?s <http://example.org/SERVICE> "SERVICE" }')
    >>> refuse_service("SELECT * WHERE { SERVICE <http://169.254.169.254/> { ?s ?p ?o } }")
    Traceback (most recent call last):
    ...
    campata.stores.graph.base.SparqlServiceNotAllowedError: federated queries (SERVICE) are not allowed
    """
    if _SERVICE.search(_LEXICAL_SKIP.sub(" ", text)):
        raise SparqlServiceNotAllowedError("federated queries (SERVICE) are not allowed")


def refuse_load(text: str) -> None:
    """Raise :class:`SparqlServiceNotAllowedError` when an update contains ``LOAD`` (SPARQL 1.1
    Update §3.1.4) or ``SERVICE``, outside strings, IRIs and comments.

    >>> refuse_load('INSERT DATA { GRAPH <http://example.org/g> { <http://example.org/a> <http://example.org/p> "LOAD" } }')
    >>> refuse_load("LOAD <file:///etc/passwd> INTO GRAPH <http://example.org/g>")
    Traceback (most recent call last):
    ...
    campata.stores.graph.base.SparqlServiceNotAllowedError: LOAD is not allowed: graphs are loaded with replace_graph()
    """
    stripped = _LEXICAL_SKIP.sub(" ", text)
    if _LOAD.search(stripped):
        raise SparqlServiceNotAllowedError("LOAD is not allowed: graphs are loaded with replace_graph()")
    if _SERVICE.search(stripped):
        raise SparqlServiceNotAllowedError("federated queries (SERVICE) are not allowed")
