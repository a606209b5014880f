"""One conformance suite for the graph stores: every test runs on the embedded pyoxigraph store and
on the remote store talking to two real SPARQL 1.1 servers, `oxigraph serve` and Apache Jena Fuseki
with TDB2 (the `graph_store` fixture). Where SPARQL leaves a behaviour to the server, the test says
what each one does (FROM_IS_THE_DEFAULT_GRAPH).

Expected answers are worked out from the test data with rdflib (an independent RDF library) or by
hand, and the serialised answers are parsed back with rdflib, json and csv.
"""

from __future__ import annotations

import csv
import io
import json
import time
from pathlib import Path

import pytest
import rdflib
from rdflib.compare import isomorphic
from rdflib.query import Result

from campata.stores.graph.base import (
    Dataset,
    GraphStore,
    QueryForm,
    RdfFormat,
    RdfSyntaxError,
    ResultFormat,
    ResultFormatError,
    SparqlSyntaxError,
    SparqlTimeoutError,
    SparqlUpdateNotAllowedError,
)

XSD = "http://www.w3.org/2001/XMLSchema#"
EX = "http://example.org/"
G1 = "https://campata.example/graph/model/1"
G2 = "https://campata.example/graph/scene/2"

# A small model graph with every kind of term the services write: IRIs, typed numbers, booleans,
# language-tagged and plain strings, one with tab/newline/quote/non-ASCII characters, a blank node.
MODEL_NT = f"""\
<{EX}pier1> <http://www.w3.org/1999/02/22-rdf-syntax-ns#type> <https://w3id.org/bot#Element> .
<{EX}pier1> <{EX}globalId> "2O2Fr$t4X7Zf8NOew3FLOH" .
<{EX}pier1> <{EX}height> "7.25"^^<{XSD}decimal> .
<{EX}pier1> <{EX}index> "3"^^<{XSD}integer> .
<{EX}pier1> <{EX}loadBearing> "true"^^<{XSD}boolean> .
<{EX}pier1> <{EX}label> "pila"@it .
<{EX}pier1> <{EX}note> "line one\\nline\\ttwo \\"quoted\\" – Napoli" .
<{EX}pier1> <{EX}material> _:concrete .
_:concrete <{EX}name> "C35/45" .
""".encode()

SCENE_NT = f"""\
<{EX}scene> <{EX}contains> <{EX}pier1> .
<{EX}scene> <{EX}name> "Volto Santo" .
""".encode()


def nt(triples: list[tuple[str, str, str]]) -> bytes:
    return "".join(f"<{s}> <{p}> {o} .\n" for s, p, o in triples).encode()


def load(store: GraphStore, graph: str, data: bytes, rdf_format: RdfFormat = RdfFormat.NTRIPLES) -> None:
    store.replace_graph(graph, io.BytesIO(data), rdf_format)


def rdflib_graph(data: bytes, rdf_format: str = "nt") -> rdflib.Graph:
    graph = rdflib.Graph()
    graph.parse(data=data, format=rdf_format)
    return graph


@pytest.fixture
def loaded(graph_store: GraphStore) -> GraphStore:
    load(graph_store, G1, MODEL_NT)
    load(graph_store, G2, SCENE_NT)
    return graph_store


# ---- loading, named graphs, counts --------------------------------------------------------------


def test_replaced_graphs_are_listed_and_counted(loaded: GraphStore) -> None:
    assert loaded.named_graphs() == sorted([G1, G2])
    assert loaded.triple_count(G1) == len(rdflib_graph(MODEL_NT)) == 9
    assert loaded.triple_count(G2) == 2
    assert loaded.triple_count() == 11
    assert loaded.triple_count("https://campata.example/graph/absent") == 0


def test_default_graph_of_a_query_is_the_union_of_named_graphs(loaded: GraphStore) -> None:
    rows = loaded.select(f"SELECT ?name WHERE {{ <{EX}scene> <{EX}contains> ?e . ?e <{EX}label> ?name }}")
    assert rows == [{"name": "pila"}]


def test_graph_clause_reads_one_named_graph(loaded: GraphStore) -> None:
    rows = loaded.select(f"SELECT ?s WHERE {{ GRAPH <{G2}> {{ ?s <{EX}name> ?n }} }}")
    assert rows == [{"s": f"{EX}scene"}]


def test_select_converts_typed_literals_to_python_values(loaded: GraphStore) -> None:
    (row,) = loaded.select(
        f"SELECT ?h ?i ?b ?l ?note ?m WHERE {{ <{EX}pier1> <{EX}height> ?h ; <{EX}index> ?i ; "
        f"<{EX}loadBearing> ?b ; <{EX}label> ?l ; <{EX}note> ?note ; <{EX}material> ?m }}"
    )
    assert row["h"] == 7.25 and isinstance(row["h"], float)
    assert row["i"] == 3 and isinstance(row["i"], int) and not isinstance(row["i"], bool)
    assert row["b"] is True
    assert row["l"] == "pila"
    assert row["note"] == 'line one\nline\ttwo "quoted" – Napoli'
    assert isinstance(row["m"], str) and row["m"].startswith("_:")


def test_select_gives_none_for_an_unbound_variable(loaded: GraphStore) -> None:
    rows = loaded.select(f"SELECT ?s ?x WHERE {{ ?s <{EX}name> \"Volto Santo\" OPTIONAL {{ ?s <{EX}nothing> ?x }} }}")
    assert rows == [{"s": f"{EX}scene", "x": None}]


def test_replace_graph_replaces_the_previous_content(loaded: GraphStore) -> None:
    load(loaded, G1, nt([(f"{EX}deck", f"{EX}name", '"deck"')]))
    assert loaded.triple_count(G1) == 1
    assert loaded.select(f"SELECT ?s WHERE {{ GRAPH <{G1}> {{ ?s ?p ?o }} }}") == [{"s": f"{EX}deck"}]
    assert loaded.triple_count(G2) == 2  # the other graph is untouched


def test_replace_graph_reads_turtle_from_a_file_path(graph_store: GraphStore, tmp_path: Path) -> None:
    path = tmp_path / "model.ttl"
    path.write_text(f'@prefix ex: <{EX}> .\nex:a ex:p 1, 2 ; ex:q "x" .\n', encoding="utf-8")
    graph_store.replace_graph(G1, path, RdfFormat.TURTLE)
    assert graph_store.triple_count(G1) == 3
    assert sorted(r["o"] for r in graph_store.select(f"SELECT ?o WHERE {{ <{EX}a> <{EX}p> ?o }}")) == [1, 2]


def test_replace_graph_with_bad_rdf_midway_keeps_the_old_content(loaded: GraphStore) -> None:
    before = loaded.query(f"CONSTRUCT {{ ?s ?p ?o }} WHERE {{ GRAPH <{G1}> {{ ?s ?p ?o }} }}", ResultFormat.NTRIPLES)
    valid = nt([(f"{EX}n{i}", f"{EX}p", f'"{i}"') for i in range(20_000)])
    with pytest.raises(RdfSyntaxError):
        load(loaded, G1, valid + b"<http://example.org/broken> <http://example.org/p> .\n" + valid)
    after = loaded.query(f"CONSTRUCT {{ ?s ?p ?o }} WHERE {{ GRAPH <{G1}> {{ ?s ?p ?o }} }}", ResultFormat.NTRIPLES)
    assert isomorphic(rdflib_graph(after.body), rdflib_graph(MODEL_NT))
    assert isomorphic(rdflib_graph(after.body), rdflib_graph(before.body))
    assert loaded.triple_count() == 11


def test_replace_graph_with_bad_rdf_creates_no_graph(graph_store: GraphStore) -> None:
    with pytest.raises(RdfSyntaxError):
        load(graph_store, G1, nt([(f"{EX}a", f"{EX}p", '"1"')]) + b"not n-triples\n")
    assert graph_store.named_graphs() == []
    assert graph_store.triple_count() == 0


def test_drop_graph_removes_one_graph_and_ignores_an_absent_one(loaded: GraphStore) -> None:
    loaded.drop_graph(G1)
    loaded.drop_graph("https://campata.example/graph/absent")
    assert loaded.named_graphs() == [G2]
    assert loaded.triple_count() == 2


def test_graph_iri_must_be_a_valid_iri(graph_store: GraphStore) -> None:
    for bad in ("not an iri", "http://example.org/a b", "http://example.org/>"):
        with pytest.raises(ValueError):
            load(graph_store, bad, SCENE_NT)
        with pytest.raises(ValueError):
            graph_store.drop_graph(bad)
        with pytest.raises(ValueError):
            graph_store.triple_count(bad)


# ---- updates --------------------------------------------------------------------------------


def test_update_inserts_and_deletes(loaded: GraphStore) -> None:
    loaded.update(f'INSERT DATA {{ GRAPH <{G2}> {{ <{EX}scene> <{EX}status> "open" }} }}')
    assert loaded.triple_count(G2) == 3
    loaded.update(f"DELETE WHERE {{ GRAPH <{G2}> {{ <{EX}scene> <{EX}status> ?x }} }}")
    assert loaded.triple_count(G2) == 2


def test_update_with_a_syntax_error_is_refused_and_changes_nothing(loaded: GraphStore) -> None:
    with pytest.raises(SparqlSyntaxError):
        loaded.update(f"INSERT DATA {{ GRAPH <{G2}> {{ <{EX}a> <{EX}b> }} }}")
    assert loaded.triple_count() == 11


# ---- queries: forms, formats, errors ---------------------------------------------------------


SELECT_ALL_G1 = f"SELECT ?s ?p ?o WHERE {{ GRAPH <{G1}> {{ ?s ?p ?o }} }}"


def expected_rows(data: bytes) -> set[tuple]:
    """The (s, p, o) rows rdflib reads from ``data``, blank nodes collapsed to one marker."""
    return {tuple("BNODE" if isinstance(t, rdflib.BNode) else t for t in triple) for triple in rdflib_graph(data)}


@pytest.mark.parametrize("result_format", [ResultFormat.JSON, ResultFormat.XML, ResultFormat.CSV, ResultFormat.TSV])
def test_select_answers_parse_back_to_the_loaded_triples(loaded: GraphStore, result_format: ResultFormat) -> None:
    answer = loaded.query(SELECT_ALL_G1, result_format)
    assert answer.form is QueryForm.SELECT
    assert answer.truncated is False
    assert answer.media_type.split(";")[0] == result_format.value
    rdflib_format = {ResultFormat.JSON: "json", ResultFormat.XML: "xml", ResultFormat.CSV: "csv", ResultFormat.TSV: "tsv"}
    result = Result.parse(io.BytesIO(answer.body), format=rdflib_format[result_format])
    rows = {tuple("BNODE" if isinstance(row[v], rdflib.BNode) else row[v] for v in ("s", "p", "o")) for row in result}
    if result_format is ResultFormat.CSV:
        # CSV carries no term types (SPARQL 1.1 Query Results CSV and TSV Formats §2): compare text,
        # and blank nodes only by being blank.
        def text(term: object) -> str:
            return "BNODE" if term == "BNODE" or str(term).startswith("_:") else str(term)

        assert {tuple(text(t) for t in r) for r in rows} == {tuple(text(t) for t in r) for r in expected_rows(MODEL_NT)}
    else:
        assert rows == expected_rows(MODEL_NT)


def test_json_answer_carries_term_types(loaded: GraphStore) -> None:
    body = json.loads(loaded.query(f"SELECT ?h ?l WHERE {{ <{EX}pier1> <{EX}height> ?h ; <{EX}label> ?l }}", ResultFormat.JSON).body)
    assert body["head"]["vars"] == ["h", "l"]
    (binding,) = body["results"]["bindings"]
    assert binding["h"] == {"type": "literal", "datatype": f"{XSD}decimal", "value": "7.25"}
    assert binding["l"] == {"type": "literal", "xml:lang": "it", "value": "pila"}


def test_csv_answer_is_rfc4180_with_a_header(loaded: GraphStore) -> None:
    body = loaded.query(f"SELECT ?note WHERE {{ <{EX}pier1> <{EX}note> ?note }}", ResultFormat.CSV).body
    rows = list(csv.reader(io.StringIO(body.decode("utf-8"), newline="")))
    assert rows == [["note"], ['line one\nline\ttwo "quoted" – Napoli']]


@pytest.mark.parametrize("result_format", [ResultFormat.TURTLE, ResultFormat.NTRIPLES])
def test_construct_answers_parse_back_to_the_loaded_graph(loaded: GraphStore, result_format: ResultFormat) -> None:
    answer = loaded.query(f"CONSTRUCT {{ ?s ?p ?o }} WHERE {{ GRAPH <{G1}> {{ ?s ?p ?o }} }}", result_format)
    assert answer.form is QueryForm.CONSTRUCT
    assert answer.media_type == result_format.value
    parsed = rdflib_graph(answer.body, "turtle" if result_format is ResultFormat.TURTLE else "nt")
    assert isomorphic(parsed, rdflib_graph(MODEL_NT))


def test_describe_answers_with_the_triples_about_a_resource(loaded: GraphStore) -> None:
    answer = loaded.query(f"DESCRIBE <{EX}scene>", ResultFormat.NTRIPLES)
    assert answer.form is QueryForm.DESCRIBE
    assert isomorphic(rdflib_graph(answer.body), rdflib_graph(SCENE_NT))


@pytest.mark.parametrize("result_format", [ResultFormat.JSON, ResultFormat.XML])
def test_ask_answers_true_and_false(loaded: GraphStore, result_format: ResultFormat) -> None:
    fmt = "json" if result_format is ResultFormat.JSON else "xml"
    yes = loaded.query(f"ASK {{ <{EX}scene> ?p ?o }}", result_format)
    no = loaded.query(f"ASK {{ <{EX}nothing> ?p ?o }}", result_format)
    assert yes.form is QueryForm.ASK
    assert Result.parse(io.BytesIO(yes.body), format=fmt).askAnswer is True
    assert Result.parse(io.BytesIO(no.body), format=fmt).askAnswer is False
    assert loaded.ask(f"ASK {{ <{EX}scene> ?p ?o }}") is True
    assert loaded.ask(f"ASK {{ <{EX}nothing> ?p ?o }}") is False


def test_result_format_must_fit_the_query_form(loaded: GraphStore) -> None:
    with pytest.raises(ResultFormatError):
        loaded.query(SELECT_ALL_G1, ResultFormat.TURTLE)
    with pytest.raises(ResultFormatError):
        loaded.query(f"CONSTRUCT WHERE {{ <{EX}scene> ?p ?o }}", ResultFormat.CSV)


def test_query_with_a_syntax_error_raises_sparql_syntax_error(loaded: GraphStore) -> None:
    for bad in ("SELECT ?s WHERE { ?s ?p }", "SELECT * WHERE { ?s ?p ?o", "DELETE", "hello"):
        with pytest.raises(SparqlSyntaxError):
            loaded.query(bad, ResultFormat.JSON)
    with pytest.raises(SparqlSyntaxError):
        loaded.select("SELECT ?s WHERE { ?s ?p }")


def test_update_sent_as_a_query_is_refused_and_changes_nothing(loaded: GraphStore) -> None:
    for update in (
        f'INSERT DATA {{ GRAPH <{G2}> {{ <{EX}a> <{EX}b> "c" }} }}',
        f"PREFIX ex: <{EX}>\n# remove the scene\nDELETE WHERE {{ GRAPH <{G2}> {{ ?s ?p ?o }} }}",
        f"DROP GRAPH <{G1}>",
        "CLEAR ALL",
    ):
        with pytest.raises(SparqlUpdateNotAllowedError):
            loaded.query(update, ResultFormat.JSON)
        with pytest.raises(SparqlSyntaxError):
            loaded.select(update)
    assert loaded.triple_count() == 11


# ---- limits and time limits ----------------------------------------------------------------


@pytest.fixture
def hundreds(graph_store: GraphStore) -> GraphStore:
    """200 triples: enough for joins of millions of solutions, quickly loaded."""
    load(graph_store, G1, nt([(f"{EX}s{i}", f"{EX}p", f'"{i}"^^<{XSD}integer>') for i in range(200)]))
    return graph_store


def test_limit_truncates_solutions_and_flags_it(hundreds: GraphStore) -> None:
    query = f"SELECT ?s ?v WHERE {{ ?s <{EX}p> ?v }} ORDER BY ?v"
    cut = hundreds.query(query, ResultFormat.JSON, limit=7)
    assert cut.truncated is True
    values = [int(b["v"]["value"]) for b in json.loads(cut.body)["results"]["bindings"]]
    assert values == list(range(7))
    exact = hundreds.query(query, ResultFormat.JSON, limit=200)
    assert exact.truncated is False
    assert len(json.loads(exact.body)["results"]["bindings"]) == 200
    assert hundreds.query(query, ResultFormat.CSV, limit=1000).truncated is False


def test_limit_truncates_construct_triples_and_flags_it(hundreds: GraphStore) -> None:
    answer = hundreds.query(f"CONSTRUCT WHERE {{ ?s <{EX}p> ?v }}", ResultFormat.NTRIPLES, limit=5)
    assert answer.truncated is True
    assert len(rdflib_graph(answer.body)) == 5


def test_limit_zero_keeps_the_header_only(hundreds: GraphStore) -> None:
    answer = hundreds.query("SELECT ?s WHERE { ?s ?p ?o }", ResultFormat.TSV, limit=0)
    assert answer.truncated is True
    assert answer.body.decode().splitlines() == ["?s"]


def test_timeout_stops_a_query_that_streams_millions_of_solutions(hundreds: GraphStore) -> None:
    # 200^3 = 8 million solutions: far more than a 0.5 s budget allows either store to produce.
    started = time.monotonic()
    with pytest.raises(SparqlTimeoutError):
        hundreds.query("SELECT * WHERE { ?a ?b ?c . ?d ?e ?f . ?g ?h ?i }", ResultFormat.JSON, timeout_s=0.5)
    assert time.monotonic() - started < 0.5 + 3.0


def test_timeout_answers_on_time_for_a_query_that_blocks_before_its_first_solution(hundreds: GraphStore) -> None:
    # COUNT over a join of 200^3 rows computes everything before producing its single solution.
    started = time.monotonic()
    with pytest.raises(SparqlTimeoutError):
        hundreds.query(
            "SELECT (COUNT(*) AS ?n) WHERE { ?a ?b ?c . ?d ?e ?f . ?g ?h ?i }", ResultFormat.JSON, timeout_s=0.3
        )
    assert time.monotonic() - started < 0.3 + 3.0


def test_a_query_within_its_time_limit_answers(hundreds: GraphStore) -> None:
    (row,) = hundreds.select("SELECT (COUNT(*) AS ?n) WHERE { ?s ?p ?o }", timeout_s=10)
    assert row == {"n": 200}
    answer = hundreds.query("SELECT ?s WHERE { ?s ?p ?o }", ResultFormat.JSON, timeout_s=10, limit=10)
    assert len(json.loads(answer.body)["results"]["bindings"]) == 10


def test_a_query_too_long_for_a_url_still_answers(hundreds: GraphStore) -> None:
    # Over 2 KB of query text: the remote store POSTs it instead of using GET.
    subjects = " ".join(f"<{EX}s{i}>" for i in range(0, 200, 2))
    query = f"SELECT ?v WHERE {{ VALUES ?s {{ {subjects} }} ?s <{EX}p> ?v }}"
    assert len(query) > 2500
    assert sorted(r["v"] for r in hundreds.select(query)) == list(range(0, 200, 2))


def test_from_named_restricts_the_graphs_a_query_sees(loaded: GraphStore) -> None:
    rows = loaded.select(f"SELECT DISTINCT ?g FROM NAMED <{G2}> WHERE {{ GRAPH ?g {{ ?s ?p ?o }} }}")
    assert rows == [{"g": G2}]


NAMES = f"SELECT ?n WHERE {{ ?s <{EX}name> ?n }}"
NAMES_IN_NAMED_GRAPHS = f"SELECT ?n WHERE {{ GRAPH ?g {{ ?s <{EX}name> ?n }} }}"


def names(store: GraphStore, query: str, dataset: Dataset | None = None) -> list[str]:
    body = json.loads(store.query(query, ResultFormat.JSON, dataset=dataset).body)
    return sorted(binding["n"]["value"] for binding in body["results"]["bindings"])


def test_a_dataset_given_with_the_query_is_the_one_it_runs_over(loaded: GraphStore) -> None:
    # G1 names the concrete "C35/45", G2 the scene "Volto Santo".
    assert names(loaded, NAMES) == ["C35/45", "Volto Santo"]
    assert names(loaded, NAMES, Dataset(default_graphs=(G2,))) == ["Volto Santo"]
    assert names(loaded, NAMES, Dataset(default_graphs=(G1, G2))) == ["C35/45", "Volto Santo"]
    assert names(loaded, NAMES, Dataset(named_graphs=(G1,))) == []  # an empty default graph
    assert names(loaded, NAMES_IN_NAMED_GRAPHS, Dataset(named_graphs=(G1,))) == ["C35/45"]
    assert names(loaded, NAMES_IN_NAMED_GRAPHS, Dataset(default_graphs=(G1, G2))) == []
    # The dataset given replaces the query's own (SPARQL 1.1 Protocol §2.1.4).
    from_g1 = f"SELECT ?n FROM <{G1}> WHERE {{ ?s <{EX}name> ?n }}"
    assert names(loaded, from_g1, Dataset(default_graphs=(G2,))) == ["Volto Santo"]


FROM_IS_THE_DEFAULT_GRAPH = {"embedded": True, "fuseki": True, "remote": False}
"""Whether the store makes a query's ``FROM`` graphs its default graph, as SPARQL 1.1 Query §13.2
says. ``oxigraph serve --union-default-graph`` (0.5) keeps the union of every graph instead; the
``/sparql`` endpoint sends a query's FROM as the protocol's dataset, which every store honours."""


def test_from_in_the_query_is_its_default_graph_where_the_store_follows_section_13_2(
    loaded: GraphStore, request: pytest.FixtureRequest
) -> None:
    answer = names(loaded, f"SELECT ?n FROM <{G2}> WHERE {{ ?s <{EX}name> ?n }}")
    if FROM_IS_THE_DEFAULT_GRAPH[request.node.callspec.params["graph_store"]]:
        assert answer == ["Volto Santo"]
    else:
        assert answer == ["C35/45", "Volto Santo"]


def test_limits_must_be_meaningful_numbers(hundreds: GraphStore) -> None:
    for bad in ({"limit": -1}, {"timeout_s": 0}, {"timeout_s": -2.0}, {"timeout_s": float("nan")}):
        with pytest.raises(ValueError):
            hundreds.query("SELECT * WHERE { ?s ?p ?o }", ResultFormat.JSON, **bad)  # type: ignore[arg-type]
    with pytest.raises(ValueError):
        hundreds.select("SELECT * WHERE { ?s ?p ?o }", timeout_s=0)


def test_a_store_closes_as_a_context_manager(graph_store: GraphStore) -> None:
    with graph_store as store:
        assert store is graph_store
        load(store, G1, SCENE_NT)


def test_federated_queries_are_refused_before_any_request_leaves(loaded: GraphStore) -> None:
    from campata.stores.graph.base import SparqlServiceNotAllowedError

    for query in (
        "SELECT * WHERE { SERVICE <http://169.254.169.254/latest/meta-data> { ?s ?p ?o } }",
        "SELECT * WHERE { ?s ?p ?o OPTIONAL { service silent <http://127.0.0.1:9/sparql> { ?s ?q ?r } } }",
    ):
        with pytest.raises(SparqlServiceNotAllowedError):
            loaded.query(query, ResultFormat.JSON)
        with pytest.raises(SparqlSyntaxError):
            loaded.select(query)
    # The word itself elsewhere is fine.
    assert loaded.select(f'SELECT ?service WHERE {{ <{EX}scene> <{EX}name> ?service FILTER(?service != "SERVICE") }}') == [
        {"service": "Volto Santo"}
    ]



def test_updates_cannot_load_or_federate(loaded: GraphStore, tmp_path: Path) -> None:
    from campata.stores.graph.base import SparqlServiceNotAllowedError

    secret = tmp_path / "secret.nt"
    secret.write_bytes(SCENE_NT)
    for update in (
        f"LOAD <{secret.as_uri()}> INTO GRAPH <{EX}stolen>",
        "load silent <http://127.0.0.1:9/data.nt>",
        f"INSERT {{ GRAPH <{EX}x> {{ ?s ?p ?o }} }} WHERE {{ SERVICE <http://127.0.0.1:9/sparql> {{ ?s ?p ?o }} }}",
    ):
        with pytest.raises(SparqlServiceNotAllowedError):
            loaded.update(update)
    assert f"{EX}stolen" not in loaded.named_graphs()
    assert loaded.triple_count() == 11


def test_ping_answers_on_a_working_store(graph_store: GraphStore) -> None:
    graph_store.ping()
