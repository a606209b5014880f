"""Real SPARQL clients (SPARQLWrapper, rdflib's SPARQLStore) against /sparql served by uvicorn."""

from __future__ import annotations

import pytest
import rdflib
from rdflib.plugins.stores.sparqlstore import SPARQLStore
from SPARQLWrapper import CSV, JSON, POST, TURTLE, XML, SPARQLWrapper
from SPARQLWrapper.SPARQLExceptions import QueryBadFormed, Unauthorized

from .conftest import EX, TRIPLES_A, TRIPLES_B, LiveEndpoint

PREFIX = f"PREFIX ex: <{EX}> PREFIX bot: <https://w3id.org/bot#>\n"
NAMES = PREFIX + "SELECT ?name WHERE { ?e a bot:Element ; ex:name ?name } ORDER BY ?name"
EXPECTED_NAMES = ["Abutment A1", 'Bearing B1, "east"', "Deck span 1", "Pier P1", "Pier P2"]


def _wrapper(live: LiveEndpoint, token: str | None = None) -> SPARQLWrapper:
    client = SPARQLWrapper(live.url)
    client.addCustomHttpHeader("Authorization", f"Bearer {token or live.token}")
    return client


def test_sparqlwrapper_reads_select_answers_in_json_xml_and_csv(live_endpoint: LiveEndpoint):
    client = _wrapper(live_endpoint)
    client.setQuery(NAMES)

    client.setReturnFormat(JSON)
    rows = client.query().convert()["results"]["bindings"]
    assert [row["name"]["value"] for row in rows] == EXPECTED_NAMES

    client.setReturnFormat(XML)
    document = client.query().convert()  # xml.dom.minidom Document
    literals = [node.firstChild.data for node in document.getElementsByTagName("literal")]
    assert literals == EXPECTED_NAMES

    client.setReturnFormat(CSV)
    lines = client.query().convert().decode().splitlines()
    assert lines[0] == "name" and len(lines) == 1 + len(EXPECTED_NAMES)


def test_sparqlwrapper_posts_queries_and_reads_construct_as_turtle(live_endpoint: LiveEndpoint):
    client = _wrapper(live_endpoint)
    client.setMethod(POST)
    client.setQuery(PREFIX + "CONSTRUCT { ?e ex:globalId ?id } WHERE { ?e ex:globalId ?id }")
    client.setReturnFormat(TURTLE)
    graph = rdflib.Graph().parse(data=client.query().convert(), format="turtle")
    assert len(graph) == 5
    assert (rdflib.URIRef(EX + "bearing1"), rdflib.URIRef(EX + "globalId"), rdflib.Literal("0BTBFw6f90Nfh9rP1dlXrb")) in graph


def test_sparqlwrapper_gets_an_error_for_an_update(live_endpoint: LiveEndpoint):
    client = _wrapper(live_endpoint)
    client.setQuery(PREFIX + "INSERT DATA { ex:x ex:y ex:z }")
    client.setReturnFormat(JSON)
    with pytest.raises(QueryBadFormed) as refused:
        client.query()
    assert "read-only" in str(refused.value)
    assert live_endpoint.store.triple_count() == TRIPLES_A + TRIPLES_B


def test_sparqlwrapper_is_told_when_its_token_is_wrong(live_endpoint: LiveEndpoint):
    client = _wrapper(live_endpoint, token="cmp_" + "a" * 12 + "_" + "b" * 43)
    client.setQuery(NAMES)
    client.setReturnFormat(JSON)
    with pytest.raises(Unauthorized):
        client.query()


@pytest.mark.parametrize("return_format", ["json", "xml"])
def test_rdflib_sparqlstore_runs_select_ask_and_construct(live_endpoint: LiveEndpoint, return_format: str):
    store = SPARQLStore(
        query_endpoint=live_endpoint.url,
        returnFormat=return_format,
        headers={"Authorization": f"Bearer {live_endpoint.token}"},
    )
    graph = rdflib.Graph(store=store)
    assert [str(row.name) for row in graph.query(NAMES)] == EXPECTED_NAMES
    assert graph.query(PREFIX + 'ASK { ?e ex:globalId "2O2Fr$t4X7Zf8NOew3FLOH" }').askAnswer is True
    if return_format == "xml":  # rdflib asks for application/rdf+xml, the endpoint converts to it
        constructed = graph.query(PREFIX + "CONSTRUCT { ?e ex:name ?n } WHERE { ?e ex:name ?n }").graph
        assert sorted(str(o) for o in constructed.objects()) == EXPECTED_NAMES
    # Graph.triples() on a SPARQLStore is a SELECT the store writes itself.
    assert len(list(graph.triples((rdflib.URIRef(EX + "deck1"), None, None)))) == 4
    store.close()
