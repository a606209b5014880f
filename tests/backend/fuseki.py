"""Apache Jena Fuseki for the tests: the second SPARQL 1.1 server beside ``oxigraph serve``.

Fuseki 5.6 (the newest on Java 17) runs from its Maven artifacts (``fuseki-server/pom.xml``,
resolved once by :mod:`tests.backend.maven`) with one TDB2 dataset in a temporary directory,
configured as a deployment would configure it for Campata (``tdb2:unionDefaultGraph true``, the
default graph of a query being the union of the named graphs) and served on a free loopback port:
``/campata/query`` (SPARQL 1.1 Query), ``/campata/update`` (SPARQL 1.1 Update) and
``/campata/store`` (Graph Store HTTP Protocol, read-write). Its queries stop after
:data:`~tests.backend.servers.ORACLE_QUERY_TIMEOUT_S` (``arq:queryTimeout``), as Oxigraph's do;
``/campata-short/query`` queries the same dataset with a time limit of :data:`SHORT_TIMEOUT_MS`.

Without Java or Maven the tests that need Fuseki skip saying so, except under CI, where they fail:
CI installs both (infra/scripts/install-system-deps.sh).
"""

from __future__ import annotations

import contextlib
from collections.abc import Iterator
from pathlib import Path
from typing import NamedTuple

import pytest

from tests.backend.maven import JavaMissing, maven_classpath
from tests.backend.servers import ORACLE_QUERY_TIMEOUT_S, _serving
from tests.backend.testdata import in_ci

POM = Path(__file__).with_name("fuseki-server") / "pom.xml"
DATASET = "campata"
MAIN_CLASS = "org.apache.jena.fuseki.main.cmds.FusekiMainCmd"
JVM_OPTIONS = ["-Xmx1g", "-XX:+UseSerialGC", "-Xshare:auto"]
"""A small heap and the serial collector: the test data is small and the machine's cores are shared."""
SHORT_TIMEOUT_MS = 500
"""The time limit of the second query service, ``/campata-short/query``."""
READY_TIMEOUT_S = 120.0
"""The JVM's start and Fuseki's first query took 5-20 s here on a loaded two-core machine."""

# The Fuseki configuration (Fuseki's configuration vocabulary and Jena's TDB2 assembler).
CONFIG_TTL = """\
PREFIX fuseki: <http://jena.apache.org/fuseki#>
PREFIX rdf:    <http://www.w3.org/1999/02/22-rdf-syntax-ns#>
PREFIX ja:     <http://jena.hpl.hp.com/2005/11/Assembler#>
PREFIX tdb2:   <http://jena.apache.org/2016/tdb#>

[] rdf:type fuseki:Server ;
   ja:context [ ja:cxtName "arq:queryTimeout" ; ja:cxtValue "{timeout_ms}" ] .

<#service> rdf:type fuseki:Service ;
    fuseki:name "{dataset}" ;
    fuseki:endpoint [ fuseki:operation fuseki:query ; fuseki:name "query" ] ;
    fuseki:endpoint [ fuseki:operation fuseki:update ; fuseki:name "update" ] ;
    fuseki:endpoint [ fuseki:operation fuseki:gsp-rw ; fuseki:name "store" ] ;
    fuseki:dataset <#dataset> .

# The same dataset, queries stopped after {short_timeout_ms} ms: the server's own time limit, tested.
<#short> rdf:type fuseki:Service ;
    fuseki:name "{dataset}-short" ;
    fuseki:endpoint [ fuseki:operation fuseki:query ; fuseki:name "query" ;
                      ja:context [ ja:cxtName "arq:queryTimeout" ; ja:cxtValue "{short_timeout_ms}" ] ] ;
    fuseki:dataset <#dataset> .

<#dataset> rdf:type tdb2:DatasetTDB2 ;
    tdb2:location "{location}" ;
    tdb2:unionDefaultGraph true .
"""


class FusekiEndpoint(NamedTuple):
    query_url: str
    update_url: str
    store_url: str

    @property
    def short_time_limit_query_url(self) -> str:
        """Queries on the same dataset that Fuseki stops after :data:`SHORT_TIMEOUT_MS`."""
        return self.query_url.replace(f"/{DATASET}/", f"/{DATASET}-short/")


def fuseki_classpath() -> str:
    """Fuseki's classpath (Maven resolves it the first time: about a minute)."""
    return maven_classpath(POM, "fuseki-classpath.txt")


@contextlib.contextmanager
def fuseki_server(tmp_dir: Path) -> Iterator[FusekiEndpoint]:
    """Fuseki with a TDB2 dataset under ``tmp_dir``, on a free loopback port; stopped on exit
    (SIGTERM: Fuseki closes the dataset) and its log scanned like every server's."""
    classpath = fuseki_classpath()
    tmp_dir = Path(tmp_dir)
    config = tmp_dir / "fuseki-config.ttl"
    location = tmp_dir / "tdb2"
    config.write_text(CONFIG_TTL.replace("{timeout_ms}", str(ORACLE_QUERY_TIMEOUT_S * 1000))
                      .replace("{short_timeout_ms}", str(SHORT_TIMEOUT_MS))
                      .replace("{dataset}", DATASET).replace("{location}", location.as_posix()))

    def command(port: int) -> list[str]:
        return ["java", *JVM_OPTIONS, "-cp", classpath, MAIN_CLASS,
                "--localhost", f"--port={port}", f"--config={config}"]

    ready = f"/{DATASET}/query?query=ASK%7B%7D"
    with _serving(command, ready, tmp_dir / "fuseki.log", env=None, ready_timeout_s=READY_TIMEOUT_S) as (port, _):
        base = f"http://127.0.0.1:{port}/{DATASET}"
        yield FusekiEndpoint(f"{base}/query", f"{base}/update", f"{base}/store")


# ---- fixtures (imported by tests/backend/conftest.py) ---------------------------------------------


@pytest.fixture(scope="session")
def fuseki_endpoint(tmp_path_factory: pytest.TempPathFactory) -> Iterator[FusekiEndpoint]:
    """(query_url, update_url, store_url) of one Fuseki for the whole test session."""
    try:
        with fuseki_server(tmp_path_factory.mktemp("fuseki")) as endpoint:
            yield endpoint
    except JavaMissing as error:
        if in_ci():
            pytest.fail(f"{error} (CI is set: Fuseki's tests must run)", pytrace=False)
        pytest.skip(f"Fuseki's tests need Java and Maven: {error}")


@pytest.fixture
def fuseki_graph(fuseki_endpoint: FusekiEndpoint):
    """A remote graph store on the session's Fuseki, emptied before the test."""
    from campata.stores.graph.remote import RemoteGraphStore

    store = RemoteGraphStore(*fuseki_endpoint, timeout_s=30.0)
    store.update("DROP SILENT ALL")
    yield store
    store.close()
