"""Query answers shared by both graph stores: collect under a row limit and a deadline, serialise.

Both :mod:`.embedded` and :mod:`.remote` obtain a pyoxigraph answer (a ``QuerySolutions`` iterator,
a ``QueryTriples`` iterator or a ``QueryBoolean``), hand it to :func:`collect`, which reads at most
``limit + 1`` items and checks the deadline between items, then to :func:`serialize`, which writes the
kept items with pyoxigraph's own serialisers. The two stores therefore answer byte-for-byte alike.
"""

from __future__ import annotations

import time
from collections.abc import Callable, Iterable, Iterator
from dataclasses import dataclass, field

import pyoxigraph as ox

from .base import QueryForm, ResultFormat, ResultFormatError, Row, SerializedResult, SparqlTimeoutError

XSD = "http://www.w3.org/2001/XMLSchema#"
_XSD_INTEGERS = {
    XSD + name
    for name in (
        "integer", "int", "long", "short", "byte", "nonNegativeInteger", "positiveInteger",
        "negativeInteger", "nonPositiveInteger", "unsignedLong", "unsignedInt", "unsignedShort",
        "unsignedByte",
    )
}
_XSD_REALS = {XSD + "decimal", XSD + "double", XSD + "float"}
_XSD_BOOLEAN = XSD + "boolean"

_SOLUTION_FORMATS = {
    ResultFormat.JSON: ox.QueryResultsFormat.JSON,
    ResultFormat.XML: ox.QueryResultsFormat.XML,
    ResultFormat.CSV: ox.QueryResultsFormat.CSV,
    ResultFormat.TSV: ox.QueryResultsFormat.TSV,
}
_GRAPH_FORMATS = {ResultFormat.TURTLE: ox.RdfFormat.TURTLE, ResultFormat.NTRIPLES: ox.RdfFormat.N_TRIPLES}

_DEADLINE_CHECK_EVERY = 64
"""Items read between two looks at the clock (a look costs about as much as reading an item)."""


@dataclass
class Collected:
    """What :func:`collect` kept of an answer: a boolean, or variables and solutions, or triples."""

    boolean: bool | None = None
    variables: list[ox.Variable] = field(default_factory=list)
    solutions: list[ox.QuerySolution] = field(default_factory=list)
    triples: list[ox.Triple] = field(default_factory=list)
    truncated: bool = False


def check_limits(timeout_s: float | None, limit: int | None) -> None:
    """Refuse a negative row limit or a time limit that is not a positive number of seconds."""
    if limit is not None and (not isinstance(limit, int) or limit < 0):
        raise ValueError(f"limit must be a non-negative integer, not {limit!r}")
    if timeout_s is not None and not (timeout_s > 0 and timeout_s < float("inf")):
        raise ValueError(f"timeout_s must be a positive number of seconds, not {timeout_s!r}")


def check_format(form: QueryForm, result_format: ResultFormat) -> None:
    """Raise :class:`ResultFormatError` when ``result_format`` cannot carry an answer of ``form``."""
    if not ResultFormat.fits(form, result_format):
        wanted = "Turtle or N-Triples" if form.returns_graph else "JSON, XML, CSV or TSV"
        raise ResultFormatError(f"a {form.value} query answers in {wanted}, not {result_format.value}")


def collect(
    answer: object,
    *,
    limit: int | None,
    deadline: float | None,
    cancelled: Callable[[], bool] = lambda: False,
) -> Collected:
    """Read a pyoxigraph answer into memory, keeping at most ``limit`` items.

    ``deadline`` is a :func:`time.monotonic` instant; it is checked between items (every
    ``_DEADLINE_CHECK_EVERY`` items), so a query producing solutions stops within one item of it.
    ``cancelled`` lets another thread stop the reading the same way.
    """
    if isinstance(answer, ox.QueryBoolean):
        return Collected(boolean=bool(answer))
    items: list = []
    truncated = False
    iterator: Iterator = iter(answer)  # type: ignore[call-overload]
    count = 0
    for item in iterator:
        count += 1
        if count % _DEADLINE_CHECK_EVERY == 0:
            _check_deadline(deadline, cancelled)
        if limit is not None and len(items) >= limit:
            truncated = True
            break
        items.append(item)
    _check_deadline(deadline, cancelled)
    if isinstance(answer, ox.QuerySolutions):
        return Collected(variables=list(answer.variables), solutions=items, truncated=truncated)
    return Collected(triples=items, truncated=truncated)


def _check_deadline(deadline: float | None, cancelled: Callable[[], bool]) -> None:
    if cancelled() or (deadline is not None and time.monotonic() > deadline):
        raise SparqlTimeoutError("the query ran past its time limit")


def serialize(collected: Collected, form: QueryForm, result_format: ResultFormat) -> SerializedResult:
    """Serialise what :func:`collect` kept, with pyoxigraph's result and RDF serialisers."""
    check_format(form, result_format)
    if form.returns_graph:
        body = ox.serialize(collected.triples, format=_GRAPH_FORMATS[result_format])
        media_type = result_format.value
    else:
        ox_format = _SOLUTION_FORMATS[result_format]
        media_type = ox_format.media_type
        if collected.boolean is not None:
            body = _boolean(collected.boolean).serialize(format=ox_format)
        else:
            body = _solutions(collected.variables, collected.solutions).serialize(format=ox_format)
    return SerializedResult(form=form, body=body or b"", media_type=media_type, truncated=collected.truncated)


def _boolean(value: bool) -> ox.QueryBoolean:
    return ox.parse_query_results("true" if value else "false", ox.QueryResultsFormat.TSV)  # type: ignore[return-value]


def _solutions(variables: list[ox.Variable], solutions: Iterable[ox.QuerySolution]) -> ox.QuerySolutions:
    """Rebuild a ``QuerySolutions`` from kept solutions (pyoxigraph has no constructor for it).

    The kept terms are written as SPARQL 1.1 TSV results, whose cells are RDF terms in Turtle/N-Triples
    syntax exactly as pyoxigraph prints them (SPARQL 1.1 Query Results CSV and TSV Formats §3), and
    parsed back by pyoxigraph: no term is converted by hand.
    """
    lines = ["\t".join(str(v) for v in variables)]
    for solution in solutions:
        lines.append("\t".join(_tsv_term(solution[v]) for v in variables))
    return ox.parse_query_results("\n".join(lines) + "\n", ox.QueryResultsFormat.TSV)  # type: ignore[return-value]


def _tsv_term(term: object) -> str:
    if term is None:
        return ""
    if isinstance(term, ox.Triple):
        # RDF 1.2 triple term syntax <<( s p o )>>; str(Triple) prints the bare "s p o".
        return f"<<( {_tsv_term(term.subject)} {_tsv_term(term.predicate)} {_tsv_term(term.object)} )>>"
    return str(term)


def term_to_python(term: object) -> str | int | float | bool | None:
    """A :data:`Row` value: IRIs and plain literals as ``str``, blank nodes as ``"_:id"``, xsd
    integers as ``int``, xsd decimal/double/float as ``float``, xsd:boolean as ``bool``, unbound as
    ``None``; an ill-typed literal (``"abc"^^xsd:integer``) stays a ``str``.

    >>> term_to_python(ox.Literal("42", datatype=ox.NamedNode(XSD + "integer")))
    42
    >>> term_to_python(ox.Literal("1.5E0", datatype=ox.NamedNode(XSD + "double")))
    1.5
    >>> term_to_python(ox.Literal("true", datatype=ox.NamedNode(XSD + "boolean")))
    True
    >>> term_to_python(ox.NamedNode("https://w3id.org/bot#Site")), term_to_python(None)
    ('https://w3id.org/bot#Site', None)
    """
    if term is None:
        return None
    if isinstance(term, ox.NamedNode):
        return term.value
    if isinstance(term, ox.BlankNode):
        return f"_:{term.value}"
    if isinstance(term, ox.Literal):
        datatype = term.datatype.value
        value = term.value
        try:
            if datatype in _XSD_INTEGERS:
                return int(value)
            if datatype in _XSD_REALS:
                return float(value)
            if datatype == _XSD_BOOLEAN:
                if value in ("true", "1"):
                    return True
                if value in ("false", "0"):
                    return False
        except ValueError:
            return value
        return value
    return str(term)


def rows(collected: Collected) -> list[Row]:
    """The kept solutions as :data:`Row` dictionaries, one key per projected variable."""
    names = [v.value for v in collected.variables]
    return [
        {name: term_to_python(solution[variable]) for name, variable in zip(names, collected.variables, strict=True)}
        for solution in collected.solutions
    ]
