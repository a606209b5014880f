"""Apache Jena's command-line SPARQL client, ``rsparql`` (Jena 5.6, from Maven Central), against
/sparql served by uvicorn: every query form in the result formats it asks for.

rsparql has no option for an HTTP header, so it reaches the endpoint through a loopback gateway
that adds the viewer's bearer token, as an authenticating reverse proxy in front of a deployment
would; everything else of each request (method, Accept, body) is Jena's own. Java and Maven come
with the machine (infra/scripts/install-system-deps.sh installs them elsewhere); the Jena jars are
resolved from tests/backend/sparql/jena/pom.xml once (tests/backend/maven.py).
"""

from __future__ import annotations

import http.server
import io
import json
import subprocess
import threading
from collections.abc import Iterator
from pathlib import Path

import httpx
import pytest
import rdflib

from tests.backend.maven import JavaMissing, maven_classpath

from .conftest import EX, LiveEndpoint

POM = Path(__file__).with_name("jena") / "pom.xml"
PREFIX = f"PREFIX ex: <{EX}> PREFIX bot: <https://w3id.org/bot#> "
EXPECTED_NAMES = ["Abutment A1", 'Bearing B1, "east"', "Deck span 1", "Pier P1", "Pier P2"]


@pytest.fixture(scope="session")
def jena_classpath() -> str:
    try:
        return maven_classpath(POM, "jena-cli-classpath.txt")
    except JavaMissing as error:
        pytest.skip(f"Jena's rsparql needs Java and Maven: {error}")


@pytest.fixture
def gateway(live_endpoint: LiveEndpoint) -> Iterator[str]:
    """A loopback reverse proxy to the endpoint that adds the bearer token to each request."""
    upstream = httpx.Client(timeout=30)

    class Forward(http.server.BaseHTTPRequestHandler):
        def _forward(self) -> None:
            length = int(self.headers.get("Content-Length") or 0)
            body = self.rfile.read(length) if length else None
            headers = {k: v for k, v in self.headers.items() if k.lower() in ("accept", "content-type")}
            headers["Authorization"] = f"Bearer {live_endpoint.token}"
            query = self.path.partition("?")[2]
            answer = upstream.request(self.command, live_endpoint.url + ("?" + query if query else ""),
                                      content=body, headers=headers)
            self.send_response(answer.status_code)
            for name in ("content-type", "vary"):
                if name in answer.headers:
                    self.send_header(name, answer.headers[name])
            self.send_header("Content-Length", str(len(answer.content)))
            self.end_headers()
            self.wfile.write(answer.content)

        do_GET = do_POST = _forward

        def log_message(self, *args) -> None:
            pass

    server = http.server.ThreadingHTTPServer(("127.0.0.1", 0), Forward)
    thread = threading.Thread(target=server.serve_forever, daemon=True)
    thread.start()
    yield f"http://127.0.0.1:{server.server_port}/sparql"
    server.shutdown()
    server.server_close()
    upstream.close()


def _rsparql(classpath: str, service: str, query: str, *options: str) -> str:
    done = subprocess.run(
        # Quick start-up flags: the client's work is tiny, the JVM's start is most of a run.
        ["java", "-XX:TieredStopAtLevel=1", "-XX:+UseSerialGC", "-Xshare:auto", "-cp", classpath,
         "arq.rsparql", "--service", service, *options, query],
        capture_output=True, text=True, timeout=120,
    )
    assert done.returncode == 0, done.stderr[-2000:]
    return done.stdout


@pytest.fixture
def graph_store(embedded_graph):
    """The embedded store only: each rsparql run starts a JVM (about a second), and the remote
    store is read by the same endpoint code that the Python clients test on both stores."""
    return embedded_graph


def test_rsparql_runs_select_in_json_by_get_and_in_tsv_by_post(jena_classpath, gateway):
    names = PREFIX + "SELECT ?name WHERE { ?e a bot:Element ; ex:name ?name } ORDER BY ?name"
    as_json = json.loads(_rsparql(jena_classpath, gateway, names, "--results=json"))
    assert [b["name"]["value"] for b in as_json["results"]["bindings"]] == EXPECTED_NAMES
    text = _rsparql(jena_classpath, gateway, names, "--results=tsv", "--post")
    parsed = rdflib.query.Result.parse(io.BytesIO(text.encode()), format="tsv")
    assert [str(row[0]) for row in parsed] == EXPECTED_NAMES


def test_rsparql_runs_ask(jena_classpath, gateway):
    yes = _rsparql(jena_classpath, gateway, PREFIX + 'ASK { ?e ex:globalId "2O2Fr$t4X7Zf8NOew3FLOH" }', "--results=json")
    assert json.loads(yes)["boolean"] is True


def test_rsparql_runs_construct_and_describe(jena_classpath, gateway):
    constructed = _rsparql(jena_classpath, gateway, PREFIX + "CONSTRUCT { ?e ex:name ?n } WHERE { ?e ex:name ?n }",
                           "--results=ttl")
    graph = rdflib.Graph().parse(data=constructed, format="turtle")
    assert sorted(str(o) for o in graph.objects()) == EXPECTED_NAMES
    described = _rsparql(jena_classpath, gateway, f"DESCRIBE <{EX}deck1>", "--results=RDF/XML")
    graph = rdflib.Graph().parse(data=described, format="xml")
    assert {str(s) for s in graph.subjects()} == {EX + "deck1"} and len(graph) == 4
