"""RDF terms in N-Triples syntax for SPARQL ``INSERT DATA`` / ``DELETE DATA`` text, serialised by
pyoxigraph so that every IRI is validated and every literal escaped by the library.

>>> iri("urn:campata:scene:1")
'<urn:campata:scene:1>'
>>> string('a "quoted" name')
'"a \\\\"quoted\\\\" name"'
>>> integer(42)
'"42"^^<http://www.w3.org/2001/XMLSchema#integer>'
>>> double(0.5)
'"0.5"^^<http://www.w3.org/2001/XMLSchema#double>'
"""

from __future__ import annotations

from pyoxigraph import Literal, NamedNode

from campata import vocab


def iri(value: str) -> str:
    return str(NamedNode(value))


def string(value: str) -> str:
    return str(Literal(value))


def typed(value: str, datatype: str) -> str:
    return str(Literal(value, datatype=NamedNode(datatype)))


def integer(value: int) -> str:
    return typed(str(int(value)), vocab.XSD + "integer")


def double(value: float) -> str:
    return typed(repr(float(value)), vocab.XSD + "double")


def date_time(value: str) -> str:
    """An ``xsd:dateTime`` literal of an ISO 8601 text."""
    return typed(value, vocab.XSD + "dateTime")
