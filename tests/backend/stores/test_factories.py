"""The factories open the store and the lake that the settings describe."""

from __future__ import annotations

import io
from pathlib import Path

import pytest

from campata.config import Settings
from campata.stores.graph import GraphStoreError, open_graph_store
from campata.stores.graph.base import RdfFormat
from campata.stores.graph.embedded import EmbeddedGraphStore
from campata.stores.graph.remote import RemoteGraphStore
from campata.stores.lake import LakeError, open_lake
from campata.stores.lake.filesystem import FilesystemLake
from campata.stores.lake.s3 import S3Lake
from tests.backend.servers import MinioEndpoint, OxigraphEndpoint

TRIPLE = b'<http://example.org/a> <http://example.org/p> "1" .\n'


def test_defaults_open_the_embedded_store_and_the_filesystem_lake_under_data_dir(tmp_path: Path) -> None:
    settings = Settings(data_dir=tmp_path / "data")
    store = open_graph_store(settings)
    try:
        assert isinstance(store, EmbeddedGraphStore)
        store.replace_graph("https://campata.example/g", io.BytesIO(TRIPLE), RdfFormat.NTRIPLES)
    finally:
        store.close()
    assert (tmp_path / "data" / "graph").is_dir()
    lake = open_lake(settings)
    assert isinstance(lake, FilesystemLake)
    lake.put_bytes("a", b"x")
    assert (tmp_path / "data" / "lake" / "objects" / "a").read_bytes() == b"x"


def test_sparql_settings_open_the_remote_store(oxigraph_endpoint: OxigraphEndpoint) -> None:
    settings = Settings(
        graph="sparql",
        graph_query_url=oxigraph_endpoint.query_url,
        graph_update_url=oxigraph_endpoint.update_url,
        graph_store_url=oxigraph_endpoint.store_url,
    )
    store = open_graph_store(settings)
    assert isinstance(store, RemoteGraphStore)
    store.ping()
    store.close()


def test_sparql_settings_without_urls_are_refused() -> None:
    with pytest.raises(GraphStoreError, match="CAMPATA_GRAPH_QUERY_URL"):
        open_graph_store(Settings(graph="sparql", graph_query_url="", graph_update_url="", graph_store_url=""))


def test_s3_settings_open_the_s3_lake(minio_endpoint: MinioEndpoint) -> None:
    settings = Settings(
        lake="s3",
        s3_endpoint=minio_endpoint.endpoint,
        s3_access_key=minio_endpoint.access_key,
        s3_secret_key=minio_endpoint.secret_key,
        s3_secure=False,
        s3_bucket="campata-factory-test",
    )
    lake = open_lake(settings)
    assert isinstance(lake, S3Lake)
    lake.put_bytes("a", b"x")
    assert lake.get_bytes("a") == b"x"
    lake.remove_bucket()


def test_s3_settings_without_an_endpoint_are_refused() -> None:
    with pytest.raises(LakeError, match="CAMPATA_S3_ENDPOINT"):
        open_lake(Settings(lake="s3", s3_endpoint=""))
