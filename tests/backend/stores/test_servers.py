"""The test servers themselves: a missing binary is a clear failure, and servers stop at exit."""

from __future__ import annotations

from pathlib import Path

import httpx
import pytest

from tests.backend.servers import ServerBinaryMissing, minio_server, oxigraph_server


def test_a_missing_minio_binary_names_the_make_target(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setenv("CAMPATA_MINIO_BIN", str(tmp_path / "no-minio-here"))
    with pytest.raises(ServerBinaryMissing, match="make install-minio"):
        with minio_server(tmp_path):
            pass


def test_servers_answer_inside_the_block_and_are_gone_after(tmp_path: Path) -> None:
    with oxigraph_server(tmp_path / "ox") as (query_url, _update_url, _store_url):
        assert httpx.get(query_url, params={"query": "ASK {}"}).status_code == 200
    with pytest.raises(httpx.TransportError):
        httpx.get(query_url, params={"query": "ASK {}"}, timeout=2)
    with minio_server(tmp_path / "minio") as (endpoint, _access_key, _secret_key):
        assert httpx.get(f"http://{endpoint}/minio/health/ready").status_code == 200
        assert httpx.get(f"http://{endpoint}/").status_code == 403  # signatures are enforced
    with pytest.raises(httpx.TransportError):
        httpx.get(f"http://{endpoint}/minio/health/ready", timeout=2)
