"""Behaviour specific to the S3 lake on a real MinIO server: the bucket, the SHA-256 metadata as
another S3 client sees it, signatures, and a server that is down, stopped or refuses the keys."""

from __future__ import annotations

import io
import time
from pathlib import Path

import httpx
import pytest
from minio import Minio

from campata.stores.lake.base import LakeError
from campata.stores.lake.s3 import S3Lake
from tests.backend.servers import MinioEndpoint, free_port, minio_server

from tests.backend.stores.streams import GeneratedStream, sha256

MiB = 1024 * 1024


def raw_client(endpoint: MinioEndpoint) -> Minio:
    return Minio(endpoint.endpoint, endpoint.access_key, endpoint.secret_key, secure=False)


def test_a_missing_bucket_is_created_and_an_existing_one_reused(minio_endpoint: MinioEndpoint) -> None:
    client = raw_client(minio_endpoint)
    first = S3Lake(*minio_endpoint, "campata-shared-bucket", secure=False)
    try:
        assert client.bucket_exists("campata-shared-bucket")
        first.put_bytes("a", b"1")
        second = S3Lake(*minio_endpoint, "campata-shared-bucket", secure=False)
        assert second.get_bytes("a") == b"1"
    finally:
        first.remove_bucket()
    assert not client.bucket_exists("campata-shared-bucket")


@pytest.mark.parametrize("seekable", [True, False], ids=["seekable", "unknown-length"])
def test_the_sha256_is_object_metadata_for_any_s3_client(s3_lake: S3Lake, minio_endpoint: MinioEndpoint, seekable: bool) -> None:
    if seekable:
        data = bytes(range(256)) * 4096
        stream, expected = io.BytesIO(data), sha256(data)
    else:
        generated = GeneratedStream(9 * MiB)
        stream, expected = generated, None
    info = s3_lake.put("models/1/source.ifc", stream, "application/x-step")  # type: ignore[arg-type]
    expected = expected or generated.digest.hexdigest()
    assert info.sha256 == expected
    head = raw_client(minio_endpoint).stat_object(s3_lake.bucket, "models/1/source.ifc")
    assert head.metadata["x-amz-meta-sha256"] == expected
    assert head.content_type == "application/x-step"
    # Staging objects of unknown-length uploads are gone.
    names = [o.object_name for o in raw_client(minio_endpoint).list_objects(s3_lake.bucket, recursive=True)]
    assert names == ["models/1/source.ifc"]


def test_a_presigned_url_stops_working_when_it_expires(s3_lake: S3Lake) -> None:
    s3_lake.put_bytes("images/1.jpg", b"jpeg")
    url = s3_lake.presigned_url("images/1.jpg", expires_s=1)
    assert url is not None
    time.sleep(2.1)
    assert httpx.get(url).status_code == 403


def test_presigned_url_lifetime_is_bounded(s3_lake: S3Lake) -> None:
    with pytest.raises(ValueError):
        s3_lake.presigned_url("a", expires_s=0)
    with pytest.raises(ValueError):
        s3_lake.presigned_url("a", expires_s=8 * 24 * 3600)


def test_part_size_below_the_s3_minimum_is_refused(minio_endpoint: MinioEndpoint) -> None:
    with pytest.raises(ValueError, match="part_size"):
        S3Lake(*minio_endpoint, "campata-never", secure=False, part_size=1024)


def test_a_server_nobody_listens_on_raises_lake_error() -> None:
    with pytest.raises(LakeError, match="127.0.0.1"):
        S3Lake(f"127.0.0.1:{free_port()}", "user", "password", "campata", secure=False, connect_timeout_s=2)


def test_wrong_credentials_raise_lake_error(minio_endpoint: MinioEndpoint) -> None:
    with pytest.raises(LakeError, match="AccessDenied|InvalidAccessKeyId|SignatureDoesNotMatch"):
        S3Lake(minio_endpoint.endpoint, minio_endpoint.access_key, "wrong-secret-key", "campata", secure=False)


def test_a_server_that_stops_turns_every_call_into_lake_error(tmp_path: Path) -> None:
    with minio_server(tmp_path) as endpoint:
        lake = S3Lake(*endpoint, "campata", secure=False, connect_timeout_s=2)
        lake.put_bytes("a/1", b"1")
    for operation in (
        lambda: lake.put_bytes("a/2", b"2"),
        lambda: lake.put("a/3", GeneratedStream(1024), "text/plain"),  # type: ignore[arg-type]
        lambda: lake.get_bytes("a/1"),
        lambda: lake.stat("a/1"),
        lambda: list(lake.list()),
        lambda: lake.delete("a/1"),
        lambda: lake.delete_prefix("a/"),
        lambda: lake.ping(),
    ):
        with pytest.raises(LakeError, match="S3 lake"):
            operation()
