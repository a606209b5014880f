"""The /sparql endpoint against the SPARQL 1.1 Protocol, on both graph stores (``graph_store``).

Expected answers are read by hand off the test graph in conftest.py; result documents are parsed
with independent readers (json, csv, xml.etree, rdflib) rather than compared as bytes.
"""

from __future__ import annotations

import csv
import http.server
import io
import json
import threading
import xml.etree.ElementTree as ET
from collections.abc import Iterator

import pytest
import rdflib

from campata.api.routes.sparql import LIMIT_HEADER, MAX_QUERY_BYTES, MAX_URL_QUERY_BYTES, TRUNCATED_HEADER

from .conftest import EX, MODEL_A, MODEL_B, TRIPLES_A, TRIPLES_B, Endpoint

PREFIX = f"PREFIX ex: <{EX}> PREFIX bot: <https://w3id.org/bot#>\n"
NAME_BY_GLOBAL_ID = PREFIX + 'SELECT ?element ?name WHERE { ?element ex:globalId "1kTvXnbbzCWw8lcMd1dR4o" ; ex:name ?name }'
# By the names' text: SPARQL leaves the order of a simple literal and a language-tagged one ("Deck
# span 1"@en) to the store (SPARQL 1.1 Query §15.1); Oxigraph and Fuseki order them differently.
ALL_NAMES = PREFIX + "SELECT ?name WHERE { ?e a bot:Element ; ex:name ?name } ORDER BY STR(?name)"
EXPECTED_NAMES = ["Abutment A1", 'Bearing B1, "east"', "Deck span 1", "Pier P1", "Pier P2"]
PIERS_CONSTRUCT = PREFIX + (
    "PREFIX ifc: <https://standards.buildingsmart.org/IFC/DEV/IFC4_3/OWL#>\n"
    "CONSTRUCT { ?e ex:name ?name } WHERE { ?e a ifc:IfcPier ; ex:name ?name }"
)
SRX = "{http://www.w3.org/2005/sparql-results#}"


def _names_json(body: bytes) -> list[str]:
    return [row["name"]["value"] for row in json.loads(body)["results"]["bindings"]]


def _pier_graph() -> rdflib.Graph:
    expected = rdflib.Graph()
    ex = rdflib.Namespace(EX)
    expected.add((ex.pier1, ex.name, rdflib.Literal("Pier P1")))
    expected.add((ex.pier2, ex.name, rdflib.Literal("Pier P2")))
    return expected


def _isomorphic(body: bytes, rdf_format: str, expected: rdflib.Graph) -> bool:
    graph = rdflib.Graph().parse(data=body, format=rdf_format)
    return graph.isomorphic(expected)


# ---- the three bindings of the query operation (SPARQL 1.1 Protocol §2.1) ------------------------


def test_a_get_query_answers_in_sparql_results_json_by_default(endpoint: Endpoint):
    answer = endpoint.client.get("/sparql", params={"query": NAME_BY_GLOBAL_ID}, headers=endpoint.headers)
    assert answer.status_code == 200, answer.text
    assert answer.headers["content-type"].startswith("application/sparql-results+json")
    document = answer.json()
    assert document["head"]["vars"] == ["element", "name"]
    (row,) = document["results"]["bindings"]
    assert row["element"] == {"type": "uri", "value": EX + "pier2"}
    assert row["name"]["value"] == "Pier P2"


def test_a_form_encoded_post_and_a_sparql_query_post_give_the_same_answer(endpoint: Endpoint):
    by_form = endpoint.client.post("/sparql", data={"query": ALL_NAMES}, headers=endpoint.headers)
    by_body = endpoint.client.post(
        "/sparql",
        content=ALL_NAMES.encode(),
        headers={**endpoint.headers, "Content-Type": "application/sparql-query"},
    )
    assert by_form.status_code == by_body.status_code == 200
    assert _names_json(by_form.content) == _names_json(by_body.content) == EXPECTED_NAMES


def test_the_default_graph_is_the_union_of_the_named_graphs(endpoint: Endpoint):
    count = PREFIX + "SELECT (COUNT(*) AS ?n) WHERE { ?s ?p ?o }"
    answer = endpoint.client.get("/sparql", params={"query": count}, headers=endpoint.headers)
    assert int(answer.json()["results"]["bindings"][0]["n"]["value"]) == TRIPLES_A + TRIPLES_B


def test_named_graphs_are_queried_with_from_named_and_graph(endpoint: Endpoint):
    query = PREFIX + f"SELECT ?name FROM NAMED <{MODEL_B}> WHERE {{ GRAPH ?g {{ ?e ex:name ?name }} }} ORDER BY ?name"
    answer = endpoint.client.get("/sparql", params={"query": query}, headers=endpoint.headers)
    assert answer.status_code == 200, answer.text
    assert _names_json(answer.content) == ["Abutment A1", 'Bearing B1, "east"']


def test_an_ask_query_answers_true_or_false(endpoint: Endpoint):
    for text, expected in [
        (PREFIX + 'ASK { ?e ex:globalId "3cUkl32yn9qRSPvBJVyWYp" }', True),
        (PREFIX + 'ASK { ?e ex:globalId "no-such-element-000000" }', False),
    ]:
        answer = endpoint.client.get("/sparql", params={"query": text}, headers=endpoint.headers)
        assert answer.json()["boolean"] is expected


# ---- content negotiation ------------------------------------------------------------------------


def test_select_answers_in_xml_csv_and_tsv_on_request(endpoint: Endpoint):
    def get(accept: str):
        answer = endpoint.client.get("/sparql", params={"query": ALL_NAMES}, headers={**endpoint.headers, "Accept": accept})
        assert answer.status_code == 200, answer.text
        return answer

    xml_answer = get("application/sparql-results+xml")
    assert xml_answer.headers["content-type"].startswith("application/sparql-results+xml")
    root = ET.fromstring(xml_answer.content)
    assert [node.text for node in root.iter(SRX + "literal")] == EXPECTED_NAMES

    csv_answer = get("text/csv")
    assert csv_answer.headers["content-type"].startswith("text/csv")
    rows = list(csv.reader(io.StringIO(csv_answer.text)))
    assert rows == [["name"]] + [[name] for name in EXPECTED_NAMES]

    tsv_answer = get("text/tab-separated-values")
    assert tsv_answer.headers["content-type"].startswith("text/tab-separated-values")
    lines = tsv_answer.text.splitlines()
    # SPARQL 1.1 TSV: the header names variables with "?", values are RDF terms in Turtle syntax.
    assert lines[0] == "?name"
    assert lines[1:] == ['"Abutment A1"', '"Bearing B1, \\"east\\""', '"Deck span 1"@en', '"Pier P1"', '"Pier P2"']


def test_the_accept_header_is_read_with_its_quality_values(endpoint: Endpoint):
    accept = "text/csv;q=0.5, application/sparql-results+xml;q=0.9, */*;q=0.1"
    answer = endpoint.client.get("/sparql", params={"query": ALL_NAMES}, headers={**endpoint.headers, "Accept": accept})
    assert answer.headers["content-type"].startswith("application/sparql-results+xml")
    assert answer.headers["vary"] == "Accept"


def test_the_format_parameter_applies_when_the_accept_header_names_no_offered_type(endpoint: Endpoint):
    answer = endpoint.client.get(
        "/sparql",
        params={"query": ALL_NAMES, "format": "csv"},
        headers={**endpoint.headers, "Accept": "text/html,application/xhtml+xml"},
    )
    assert answer.status_code == 200
    assert answer.headers["content-type"].startswith("text/csv")


def test_construct_answers_in_turtle_by_default_and_in_other_rdf_formats_on_request(endpoint: Endpoint):
    expected = _pier_graph()
    cases = [
        (None, "text/turtle", "turtle"),
        ("application/n-triples", "application/n-triples", "nt"),
        ("application/rdf+xml", "application/rdf+xml", "xml"),
        ("application/ld+json", "application/ld+json", "json-ld"),
    ]
    for accept, media_type, rdflib_format in cases:
        headers = dict(endpoint.headers)
        if accept:
            headers["Accept"] = accept
        answer = endpoint.client.get("/sparql", params={"query": PIERS_CONSTRUCT}, headers=headers)
        assert answer.status_code == 200, (accept, answer.text)
        assert answer.headers["content-type"].split(";")[0] == media_type
        assert _isomorphic(answer.content, rdflib_format, expected), media_type


def test_describe_returns_the_triples_about_a_resource(endpoint: Endpoint):
    answer = endpoint.client.get(
        "/sparql", params={"query": f"DESCRIBE <{EX}deck1>"}, headers={**endpoint.headers, "Accept": "application/n-triples"}
    )
    assert answer.status_code == 200, answer.text
    graph = rdflib.Graph().parse(data=answer.content, format="nt")
    assert (rdflib.URIRef(EX + "deck1"), rdflib.URIRef(EX + "globalId"), rdflib.Literal("3cUkl32yn9qRSPvBJVyWYp")) in graph
    assert {str(s) for s in graph.subjects()} == {EX + "deck1"}


@pytest.mark.parametrize(("query", "accept"), [(ALL_NAMES, "image/png"), (PIERS_CONSTRUCT, "text/html, image/*")])
def test_an_accept_header_naming_no_sparql_type_gets_406(endpoint: Endpoint, query: str, accept: str):
    answer = endpoint.client.get("/sparql", params={"query": query}, headers={**endpoint.headers, "Accept": accept})
    assert answer.status_code == 406
    assert "available" in answer.json()["detail"]


@pytest.mark.parametrize(
    ("query", "accept", "media_type"),
    [
        (ALL_NAMES, "text/turtle", "application/sparql-results+json"),
        (PIERS_CONSTRUCT, "text/csv", "text/turtle"),
        (PIERS_CONSTRUCT, "application/sparql-results+json", "text/turtle"),
    ],
)
def test_asking_for_the_other_kind_of_answer_gets_the_forms_default_labelled(
        endpoint: Endpoint, query: str, accept: str, media_type: str):
    answer = endpoint.client.get("/sparql", params={"query": query}, headers={**endpoint.headers, "Accept": accept})
    assert answer.status_code == 200
    assert answer.headers["content-type"].split(";")[0] == media_type


def test_an_unknown_format_parameter_is_only_a_hint_and_is_ignored(endpoint: Endpoint):
    answer = endpoint.client.get("/sparql", params={"query": ALL_NAMES, "format": "turtle"}, headers=endpoint.headers)
    assert answer.status_code == 200
    assert answer.headers["content-type"].startswith("application/sparql-results+json")


# ---- limits -------------------------------------------------------------------------------------


def test_an_answer_over_the_result_limit_is_truncated_and_says_so(endpoint: Endpoint):
    endpoint.settings.sparql_result_limit = 3
    answer = endpoint.client.get("/sparql", params={"query": ALL_NAMES}, headers=endpoint.headers)
    assert answer.status_code == 200
    assert _names_json(answer.content) == EXPECTED_NAMES[:3]
    assert answer.headers[TRUNCATED_HEADER] == "true"
    assert answer.headers[LIMIT_HEADER] == "3"


def test_an_answer_within_the_result_limit_is_not_marked_truncated(endpoint: Endpoint):
    endpoint.settings.sparql_result_limit = 5
    answer = endpoint.client.get("/sparql", params={"query": ALL_NAMES}, headers=endpoint.headers)
    assert _names_json(answer.content) == EXPECTED_NAMES
    assert answer.headers[TRUNCATED_HEADER] == "false"


def test_the_result_limit_applies_to_construct_triples(endpoint: Endpoint):
    endpoint.settings.sparql_result_limit = 1
    answer = endpoint.client.get(
        "/sparql", params={"query": PIERS_CONSTRUCT}, headers={**endpoint.headers, "Accept": "application/n-triples"}
    )
    assert len(rdflib.Graph().parse(data=answer.content, format="nt")) == 1
    assert answer.headers[TRUNCATED_HEADER] == "true"


SLOW_QUERY = "SELECT (COUNT(*) AS ?n) WHERE { ?a ?b ?c . ?d ?e ?f . ?g ?h ?i . ?j ?k ?l . ?m ?n2 ?o }"
"""22^5 (about 5 million) solutions to count over the 22-triple test graph."""


def test_a_query_past_the_time_limit_gets_503(endpoint: Endpoint):
    endpoint.settings.sparql_timeout_s = 0.2
    answer = endpoint.client.get("/sparql", params={"query": SLOW_QUERY}, headers=endpoint.headers)
    assert answer.status_code == 503
    assert "time limit of 0.2 s" in answer.json()["detail"]


def test_a_client_may_ask_for_a_shorter_time_limit_but_not_a_longer_one(endpoint: Endpoint):
    endpoint.settings.sparql_timeout_s = 0.2
    answer = endpoint.client.get("/sparql", params={"query": SLOW_QUERY, "timeout": "600"}, headers=endpoint.headers)
    assert answer.status_code == 503 and "0.2 s" in answer.json()["detail"]
    bad = endpoint.client.get("/sparql", params={"query": ALL_NAMES, "timeout": "soon"}, headers=endpoint.headers)
    assert bad.status_code == 400


def test_an_oversize_post_body_gets_413(endpoint: Endpoint):
    padding = "#" + "x" * MAX_QUERY_BYTES + "\n"
    answer = endpoint.client.post(
        "/sparql",
        content=(padding + ALL_NAMES).encode(),
        headers={**endpoint.headers, "Content-Type": "application/sparql-query"},
    )
    assert answer.status_code == 413
    assert str(MAX_QUERY_BYTES) in answer.json()["detail"]


def test_an_oversize_get_url_gets_414(endpoint: Endpoint):
    query = ALL_NAMES + "\n#" + "x" * MAX_URL_QUERY_BYTES
    answer = endpoint.client.get("/sparql", params={"query": query}, headers=endpoint.headers)
    assert answer.status_code == 414
    assert "POST" in answer.json()["detail"]


# ---- refusals -----------------------------------------------------------------------------------


def test_a_syntax_error_gets_400_with_the_parser_message(endpoint: Endpoint):
    answer = endpoint.client.get("/sparql", params={"query": "SELECT ?x WHERE { ?x ?p }"}, headers=endpoint.headers)
    assert answer.status_code == 400
    detail = answer.json()["detail"]
    assert detail.startswith("SPARQL syntax error at line 1, column ")


def test_text_that_is_no_query_at_all_gets_400(endpoint: Endpoint):
    answer = endpoint.client.get("/sparql", params={"query": "hello graph"}, headers=endpoint.headers)
    assert answer.status_code == 400


UPDATES = [
    PREFIX + "INSERT DATA { GRAPH <urn:x> { ex:a ex:b ex:c } }",
    PREFIX + "DELETE WHERE { ?s ex:name ?o }",
    "# a comment first\nCLEAR ALL",
    f"DROP GRAPH <{MODEL_A}>",
    "LOAD <http://example.org/data.ttl>",
    PREFIX + "WITH <urn:g> DELETE { ?s ?p ?o } WHERE { ?s ?p ?o }",
]


@pytest.mark.parametrize("update", UPDATES)
def test_an_update_sent_as_a_query_is_refused_and_changes_nothing(endpoint: Endpoint, update: str):
    for answer in (
        endpoint.client.get("/sparql", params={"query": update}, headers=endpoint.headers),
        endpoint.client.post("/sparql", data={"query": update}, headers=endpoint.headers),
    ):
        assert answer.status_code == 400
        assert "read-only" in answer.json()["detail"]
    assert endpoint.store.triple_count() == TRIPLES_A + TRIPLES_B


def test_an_update_operation_is_refused_whatever_its_binding(endpoint: Endpoint):
    update = UPDATES[1]
    by_form = endpoint.client.post("/sparql", data={"update": update}, headers=endpoint.headers)
    assert by_form.status_code == 400 and "read-only" in by_form.json()["detail"]
    by_body = endpoint.client.post(
        "/sparql", content=update.encode(), headers={**endpoint.headers, "Content-Type": "application/sparql-update"}
    )
    assert by_body.status_code == 415 and "read-only" in by_body.json()["detail"]
    assert endpoint.store.triple_count() == TRIPLES_A + TRIPLES_B


def test_a_post_in_another_media_type_gets_415(endpoint: Endpoint):
    answer = endpoint.client.post("/sparql", json={"query": ALL_NAMES}, headers=endpoint.headers)
    assert answer.status_code == 415
    assert "application/sparql-query" in answer.json()["detail"]


def test_a_request_with_two_queries_gets_400_instead_of_an_answer_to_one_of_them(endpoint: Endpoint):
    ask = "ASK { }"
    two_in_url = endpoint.client.get("/sparql", params=[("query", ALL_NAMES), ("query", ask)], headers=endpoint.headers)
    two_in_form = endpoint.client.post("/sparql", data={"query": [ALL_NAMES, ask]}, headers=endpoint.headers)
    url_and_form = endpoint.client.post("/sparql", params={"query": ask}, data={"query": ALL_NAMES},
                                        headers=endpoint.headers)
    url_and_body = endpoint.client.post(
        "/sparql", params={"query": ask}, content=ALL_NAMES.encode(),
        headers={**endpoint.headers, "Content-Type": "application/sparql-query"},
    )
    for answer in (two_in_url, two_in_form, url_and_form, url_and_body):
        assert answer.status_code == 400, answer.text
        assert "exactly one query" in answer.json()["detail"]


def test_a_request_without_a_query_gets_400(endpoint: Endpoint):
    answer = endpoint.client.post("/sparql", data={"format": "json"}, headers=endpoint.headers)
    assert answer.status_code == 400
    assert "'query'" in answer.json()["detail"]


def test_query_text_must_be_utf8(endpoint: Endpoint):
    answer = endpoint.client.post(
        "/sparql", content=b"SELECT * { ?s ?p \xff }", headers={**endpoint.headers, "Content-Type": "application/sparql-query"}
    )
    assert answer.status_code == 400 and "UTF-8" in answer.json()["detail"]


# ---- access and description ---------------------------------------------------------------------


def test_the_endpoint_needs_a_token(endpoint: Endpoint):
    missing = endpoint.client.get("/sparql", params={"query": ALL_NAMES})
    assert missing.status_code == 401 and missing.headers["www-authenticate"].startswith("Bearer")
    wrong = endpoint.client.get("/sparql", params={"query": ALL_NAMES}, headers={"Authorization": "Bearer cmp_nope"})
    assert wrong.status_code == 401
    assert 'error="invalid_token"' in wrong.headers["www-authenticate"]


def test_a_get_without_a_query_returns_the_service_description(endpoint: Endpoint):
    answer = endpoint.client.get("/sparql", headers=endpoint.headers)
    assert answer.status_code == 200
    graph = rdflib.Graph().parse(data=answer.content, format="turtle")
    sd = rdflib.Namespace("http://www.w3.org/ns/sparql-service-description#")
    (service,) = graph.subjects(rdflib.RDF.type, sd.Service)
    assert str(graph.value(service, sd.endpoint)) == "http://testserver/sparql"
    assert (service, sd.supportedLanguage, sd.SPARQL11Query) in graph
    assert (service, sd.supportedLanguage, sd.SPARQL11Update) not in graph


@pytest.fixture
def listening_server() -> Iterator[tuple[str, list[str]]]:
    """A loopback HTTP server recording every request it receives."""
    hits: list[str] = []

    class Recorder(http.server.BaseHTTPRequestHandler):
        def do_GET(self):
            hits.append(self.path)
            self.send_response(500)
            self.end_headers()

        do_POST = do_GET

        def log_message(self, *args):
            pass

    server = http.server.HTTPServer(("127.0.0.1", 0), Recorder)
    thread = threading.Thread(target=server.serve_forever, daemon=True)
    thread.start()
    yield f"http://127.0.0.1:{server.server_port}/sparql", hits
    server.shutdown()
    server.server_close()


@pytest.mark.parametrize(
    "template",
    [
        "SELECT * WHERE {{ SERVICE <{url}> {{ ?s ?p ?o }} }}",
        "SELECT * WHERE {{ ?s ?p ?o .SERVICE SILENT <{url}> {{ ?s ?p ?o }} }}",
        "# SERVICE in a comment first\nselect * where {{ service <{url}> {{ ?s ?p ?o }} }}",
    ],
)
def test_a_federated_query_is_refused_before_it_reaches_out(endpoint: Endpoint, listening_server, template: str):
    url, hits = listening_server
    answer = endpoint.client.get("/sparql", params={"query": template.format(url=url)}, headers=endpoint.headers)
    assert answer.status_code == 400
    assert "SERVICE" in answer.json()["detail"]
    assert hits == []


def test_the_word_service_in_names_strings_and_iris_is_not_a_federated_query(endpoint: Endpoint):
    query = PREFIX + (
        'SELECT ?service WHERE { ?service ex:name ?n FILTER(?n != "SERVICE" && ?service != <urn:SERVICE>) } '
        "ORDER BY ?service LIMIT 1 # SERVICE"
    )
    answer = endpoint.client.get("/sparql", params={"query": query}, headers=endpoint.headers)
    assert answer.status_code == 200, answer.text
    assert answer.json()["results"]["bindings"][0]["service"]["value"] == EX + "abutment1"
