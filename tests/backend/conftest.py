"""Fixtures shared by every backend test."""

from __future__ import annotations

import sys
from pathlib import Path

import pytest

REPO_ROOT = Path(__file__).resolve().parents[2]
VECTORS_DIR = REPO_ROOT / "tests" / "vectors"
if str(REPO_ROOT) not in sys.path:
    sys.path.insert(0, str(REPO_ROOT))

from tests.backend.testdata import missing_data, shared_data_dir  # noqa: E402

# Log scraping: no secret the tests create appears in any log line (tests/backend/log_scraping.py).
from tests.backend.log_scraping import (  # noqa: E402, F401
    no_secret_in_any_log_line,
    pytest_configure,
    pytest_runtest_protocol,
    pytest_sessionfinish,
)


@pytest.fixture(scope="session")
def shared_data() -> Path:
    """The shared sample data directory: a skip without it, a failure in CI (tests/backend/testdata.py)."""
    path = shared_data_dir()
    if not path.is_dir():
        missing_data(f"shared sample data not found at {path} (set CAMPATA_SHARED_DATA)")
    return path


@pytest.fixture(scope="session")
def vectors_dir() -> Path:
    return VECTORS_DIR


# ---- graph stores and data lakes --------------------------------------------------------------
# Session-scoped real servers (one `oxigraph serve`, one MinIO per test session) and fresh
# function-scoped stores on top of them. `graph_store` and `lake` run a test once per
# implementation.

import uuid  # noqa: E402
from collections.abc import Iterator  # noqa: E402

from tests.backend.servers import (  # noqa: E402
    MinioEndpoint,
    OxigraphEndpoint,
    ServerBinaryMissing,
    minio_server,
    oxigraph_server,
)


@pytest.fixture(scope="session")
def oxigraph_endpoint(tmp_path_factory: pytest.TempPathFactory) -> Iterator[OxigraphEndpoint]:
    """(query_url, update_url, store_url) of an `oxigraph serve --union-default-graph` on loopback."""
    try:
        with oxigraph_server(tmp_path_factory.mktemp("oxigraph")) as endpoint:
            yield endpoint
    except ServerBinaryMissing as error:
        pytest.fail(str(error), pytrace=False)


@pytest.fixture(scope="session")
def minio_endpoint(tmp_path_factory: pytest.TempPathFactory) -> Iterator[MinioEndpoint]:
    """(endpoint "127.0.0.1:PORT", access_key, secret_key) of a real MinIO server on loopback."""
    try:
        with minio_server(tmp_path_factory.mktemp("minio")) as endpoint:
            yield endpoint
    except ServerBinaryMissing as error:
        pytest.fail(str(error), pytrace=False)


@pytest.fixture
def embedded_graph():
    """A fresh in-memory embedded (pyoxigraph) graph store."""
    from campata.stores.graph.embedded import EmbeddedGraphStore

    store = EmbeddedGraphStore(None)
    yield store
    store.close()


@pytest.fixture
def remote_graph(oxigraph_endpoint: OxigraphEndpoint):
    """A remote graph store on the session's Oxigraph server, emptied before the test."""
    from campata.stores.graph.remote import RemoteGraphStore

    store = RemoteGraphStore(*oxigraph_endpoint, timeout_s=30.0)
    store.update("DROP SILENT ALL")
    yield store
    store.close()


# The second SPARQL 1.1 server: Apache Jena Fuseki with TDB2 (tests/backend/fuseki.py).
from tests.backend.fuseki import fuseki_endpoint, fuseki_graph  # noqa: E402, F401


@pytest.fixture(params=["embedded", "remote", "fuseki"])
def graph_store(request: pytest.FixtureRequest):
    """Each graph store implementation in turn, fresh and empty: the embedded store, and the remote
    store on `oxigraph serve` and on Fuseki."""
    return request.getfixturevalue(f"{request.param}_graph")


@pytest.fixture
def fs_lake(tmp_path: Path):
    """A fresh filesystem lake under the test's tmp_path."""
    from campata.stores.lake.filesystem import FilesystemLake

    return FilesystemLake(tmp_path / "lake")


@pytest.fixture
def s3_lake(minio_endpoint: MinioEndpoint):
    """An S3 lake on the session's MinIO server, in a new bucket removed after the test."""
    from campata.stores.lake.s3 import S3Lake

    endpoint, access_key, secret_key = minio_endpoint
    lake = S3Lake(endpoint, access_key, secret_key, f"test-{uuid.uuid4().hex[:20]}", secure=False)
    yield lake
    lake.delete_prefix("")
    lake.remove_bucket()


@pytest.fixture(params=["file", "s3"])
def lake(request: pytest.FixtureRequest):
    """Each lake implementation in turn, fresh and empty."""
    return request.getfixturevalue("fs_lake" if request.param == "file" else "s3_lake")
