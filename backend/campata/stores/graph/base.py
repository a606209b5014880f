"""The graph store interface: the knowledge graph as named graphs behind SPARQL 1.1.

Two implementations share it: :mod:`campata.stores.graph.embedded` (pyoxigraph in this process, the
default) and :mod:`campata.stores.graph.remote` (any SPARQL 1.1 Query/Update/Graph Store endpoint,
tested against ``oxigraph serve``). Services talk to this interface only.

Conventions: the default graph of a query is the union of all named graphs; every write goes to a
named graph (one per model, one per scene, see DESIGN.md).
"""

from __future__ import annotations

from abc import ABC, abstractmethod
from dataclasses import dataclass
from enum import Enum
from pathlib import Path
from typing import BinaryIO


class GraphStoreError(Exception):
    """The store failed or is unreachable (maps to 503: retryable)."""


class SparqlSyntaxError(ValueError):
    """The query or update text is not valid SPARQL 1.1 (maps to 400)."""


class SparqlTimeoutError(Exception):
    """The query ran past its time limit (maps to 503 with Retry-After, or 408/504 at the endpoint)."""


class QueryForm(str, Enum):
    SELECT = "SELECT"
    ASK = "ASK"
    CONSTRUCT = "CONSTRUCT"
    DESCRIBE = "DESCRIBE"


class ResultFormat(str, Enum):
    """Serialisations the store can produce; values are media types."""

    JSON = "application/sparql-results+json"
    XML = "application/sparql-results+xml"
    CSV = "text/csv"
    TSV = "text/tab-separated-values"
    TURTLE = "text/turtle"
    NTRIPLES = "application/n-triples"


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
    ) -> SerializedResult:
        """Run a read-only query and serialise its answer. Raises SparqlSyntaxError for bad text and
        for an update; SparqlTimeoutError past ``timeout_s``; at most ``limit`` solutions/triples."""

    @abstractmethod
    def select(self, query: str) -> list[Row]:
        """Run a SELECT for internal use and return its rows as Python values."""

    @abstractmethod
    def ask(self, query: str) -> bool:
        """Run an ASK for internal use."""

    @abstractmethod
    def update(self, update: str) -> None:
        """Run a SPARQL 1.1 Update (INSERT DATA, DELETE WHERE, ...)."""

    @abstractmethod
    def replace_graph(self, graph_iri: str, data: Path | BinaryIO, rdf_format: RdfFormat) -> None:
        """Replace the named graph with the given RDF (bulk loader where available).
        All-or-nothing: a failure leaves the previous content of the graph in place."""

    @abstractmethod
    def drop_graph(self, graph_iri: str) -> None:
        """Remove a named graph; no error when it does not exist."""

    @abstractmethod
    def named_graphs(self) -> list[str]:
        """IRIs of all named graphs."""

    @abstractmethod
    def triple_count(self, graph_iri: str | None = None) -> int:
        """Triples in one named graph, or in the whole store when ``graph_iri`` is None."""

    def close(self) -> None:  # noqa: B027 - optional hook
        """Release files and connections."""
