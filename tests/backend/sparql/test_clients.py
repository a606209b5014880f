"""Real SPARQL clients against /sparql served by uvicorn: SPARQLWrapper with its defaults for every
query form and every return format, GET and POST; rdflib's Graph, ConjunctiveGraph and Dataset over
SPARQLStore; Apache Jena's command-line client ``rsparql`` (tests/backend/sparql/test_jena.py)."""

from __future__ import annotations

import io
import json

import pytest
import rdflib
from rdflib.plugins.stores.sparqlstore import SPARQLStore
from SPARQLWrapper import CSV, GET, JSON, JSONLD, N3, POST, RDFXML, TSV, TURTLE, XML, SPARQLWrapper
from SPARQLWrapper.SPARQLExceptions import QueryBadFormed, Unauthorized

from .conftest import EX, MODEL_A, MODEL_B, TRIPLES_A, TRIPLES_B, LiveEndpoint

PREFIX = f"PREFIX ex: <{EX}> PREFIX bot: <https://w3id.org/bot#>\n"
# By the names' text: SPARQL leaves the order of a simple literal and a language-tagged one ("Deck
# span 1"@en) to the store (SPARQL 1.1 Query §15.1); Oxigraph and Fuseki order them differently.
NAMES = PREFIX + "SELECT ?name WHERE { ?e a bot:Element ; ex:name ?name } ORDER BY STR(?name)"
ASK_PIER = PREFIX + 'ASK { ?e ex:globalId "2O2Fr$t4X7Zf8NOew3FLOH" }'
CONSTRUCT_IDS = PREFIX + "CONSTRUCT { ?e ex:globalId ?id } WHERE { ?e ex:globalId ?id }"
DESCRIBE_DECK = f"DESCRIBE <{EX}deck1>"
EXPECTED_NAMES = ["Abutment A1", 'Bearing B1, "east"', "Deck span 1", "Pier P1", "Pier P2"]
DECK = rdflib.URIRef(EX + "deck1")


def _wrapper(live: LiveEndpoint, token: str | None = None) -> SPARQLWrapper:
    client = SPARQLWrapper(live.url)
    client.addCustomHttpHeader("Authorization", f"Bearer {token or live.token}")
    return client


def _names_of(result, return_format: str) -> list[str]:
    """The names in a SELECT answer as SPARQLWrapper's convert() gives it for each format."""
    if return_format == JSON:
        return [row["name"]["value"] for row in result["results"]["bindings"]]
    if return_format == XML:  # xml.dom.minidom Document
        return [node.firstChild.data for node in result.getElementsByTagName("literal")]
    parsed = rdflib.query.Result.parse(io.BytesIO(result), format="csv" if return_format == CSV else "tsv")
    return [str(row[0]) for row in parsed]


def _graph_of(result, return_format: str) -> rdflib.Graph:
    if isinstance(result, rdflib.Graph):  # XML / RDFXML and JSON-LD are parsed by SPARQLWrapper
        return result
    return rdflib.Graph().parse(data=result, format="turtle" if return_format == TURTLE else "n3")


@pytest.mark.parametrize(("method", "return_format"), [(GET, f) for f in (None, JSON, XML, CSV, TSV)] + [(POST, None)])
def test_sparqlwrapper_select_and_ask_in_every_return_format(live_endpoint: LiveEndpoint, method, return_format):
    client = _wrapper(live_endpoint)
    client.setMethod(method)
    if return_format:
        client.setReturnFormat(return_format)
    shown = return_format or XML  # SPARQLWrapper's default
    client.setQuery(NAMES)
    assert _names_of(client.query().convert(), shown) == EXPECTED_NAMES
    client.setQuery(ASK_PIER)
    answer = client.query().convert()
    if shown == JSON:
        assert answer["boolean"] is True
    elif shown == XML:
        assert answer.getElementsByTagName("boolean")[0].firstChild.data == "true"
    else:
        assert answer.decode().strip() == "true"


@pytest.mark.parametrize(("method", "return_format"),
                         [(GET, f) for f in (None, XML, RDFXML, TURTLE, N3, JSONLD)] + [(POST, None)])
def test_sparqlwrapper_construct_and_describe_in_every_return_format(live_endpoint: LiveEndpoint, method, return_format):
    client = _wrapper(live_endpoint)
    client.setMethod(method)
    if return_format:
        client.setReturnFormat(return_format)
    shown = return_format or XML
    client.setQuery(CONSTRUCT_IDS)
    graph = _graph_of(client.query().convert(), shown)
    assert len(graph) == 5
    assert (rdflib.URIRef(EX + "bearing1"), rdflib.URIRef(EX + "globalId"), rdflib.Literal("0BTBFw6f90Nfh9rP1dlXrb")) in graph
    client.setQuery(DESCRIBE_DECK)
    described = _graph_of(client.query().convert(), shown)
    assert {str(s) for s in described.subjects()} == {str(DECK)}
    assert (DECK, rdflib.URIRef(EX + "globalId"), rdflib.Literal("3cUkl32yn9qRSPvBJVyWYp")) in described


def test_sparqlwrapper_gets_an_error_for_an_update(live_endpoint: LiveEndpoint):
    client = _wrapper(live_endpoint)
    client.setQuery(PREFIX + "INSERT DATA { ex:x ex:y ex:z }")
    client.setReturnFormat(JSON)
    with pytest.raises(QueryBadFormed) as refused:
        client.query()
    assert "read-only" in str(refused.value)
    assert live_endpoint.store.triple_count() == TRIPLES_A + TRIPLES_B


def test_sparqlwrapper_is_told_where_a_query_is_wrong(live_endpoint: LiveEndpoint):
    client = _wrapper(live_endpoint)
    second_line = "SELECT ?e WHERE { ?e ex:name ?n } ORDER BY ?n LIMT 3"
    client.setQuery(PREFIX + second_line)
    with pytest.raises(QueryBadFormed) as refused:
        client.query()
    message = str(refused.value)  # SPARQLWrapper quotes the response body as bytes
    assert f"SPARQL syntax error at line 2, column {second_line.index('LIMT') + 1}, at " in message
    assert "LIMT 3" in message


def test_sparqlwrapper_is_told_when_its_token_is_wrong(live_endpoint: LiveEndpoint):
    client = _wrapper(live_endpoint, token="cmp_" + "a" * 12 + "_" + "b" * 43)
    client.setQuery(NAMES)
    client.setReturnFormat(JSON)
    with pytest.raises(Unauthorized):
        client.query()


def _store(live: LiveEndpoint, return_format: str) -> SPARQLStore:
    return SPARQLStore(query_endpoint=live.url, returnFormat=return_format,
                       headers={"Authorization": f"Bearer {live.token}"})


@pytest.mark.parametrize("return_format", ["json", "xml", "csv"])
def test_rdflib_graph_over_sparqlstore_runs_select_ask_construct_describe_and_triples(live_endpoint, return_format):
    store = _store(live_endpoint, return_format)
    graph = rdflib.Graph(store=store)
    assert [str(row.name) for row in graph.query(NAMES)] == EXPECTED_NAMES
    if return_format != "csv":  # rdflib reads no CSV boolean
        assert graph.query(ASK_PIER).askAnswer is True
    constructed = graph.query(PREFIX + "CONSTRUCT { ?e ex:name ?n } WHERE { ?e ex:name ?n }").graph
    assert sorted(str(o) for o in constructed.objects()) == EXPECTED_NAMES
    assert len(graph.query(DESCRIBE_DECK).graph) == 4
    # Graph.triples() on a SPARQLStore is a SELECT the store writes itself.
    assert len(list(graph.triples((DECK, None, None)))) == 4
    store.close()


def test_rdflib_dataset_and_conjunctive_graph_over_sparqlstore_read_the_default_graph(live_endpoint):
    store = _store(live_endpoint, "json")
    dataset = rdflib.Dataset(store=store)  # sends default-graph-uri=urn:x-rdflib:default
    assert [str(row.name) for row in dataset.query(NAMES)] == EXPECTED_NAMES
    union = rdflib.Dataset(store=store, default_union=True)
    assert [str(row.name) for row in union.query(NAMES)] == EXPECTED_NAMES
    with pytest.warns(DeprecationWarning):
        conjunctive = rdflib.ConjunctiveGraph(store=store)
    assert [str(row.name) for row in conjunctive.query(NAMES)] == EXPECTED_NAMES
    # A named graph as rdflib reads it: default-graph-uri=<the graph>.
    model_b = conjunctive.get_context(rdflib.URIRef(MODEL_B))
    assert {str(o) for o in model_b.objects(None, rdflib.URIRef(EX + "name"))} == {"Abutment A1", 'Bearing B1, "east"'}
    assert len(list(model_b.triples((None, None, None)))) == TRIPLES_B
    assert len(rdflib.Graph(store=store, identifier=rdflib.URIRef(MODEL_A)).query(NAMES)) == 3
    assert {str(g) for g in store.contexts()} == {MODEL_A, MODEL_B}
    store.close()


def test_the_json_answers_are_sparql_results_json(live_endpoint: LiveEndpoint):
    client = _wrapper(live_endpoint)
    client.setQuery(NAMES)
    client.setReturnFormat(JSON)
    response = client.query().response
    document = json.loads(response.read())
    assert document["head"]["vars"] == ["name"]
