"""One conformance suite for both data lakes: every test runs on the filesystem lake and on the S3
lake against a real MinIO server (the `lake` fixture). Hashes are checked against hashlib over the
bytes the test itself produced."""

from __future__ import annotations

import hashlib
import io
import time
import tracemalloc
from collections.abc import Iterator
from pathlib import Path
from urllib.parse import urlparse
from urllib.request import url2pathname

import httpx
import pytest

from campata.stores.lake.base import Lake, ObjectInfo, ObjectNotFoundError
from campata.stores.lake.filesystem import FilesystemLake
from tests.backend.stores.streams import FailingStream, GeneratedStream, sha256

MiB = 1024 * 1024


def read_in_chunks(lake: Lake, key: str) -> Iterator[bytes]:
    with lake.open(key) as stream:
        while chunk := stream.read(MiB):
            yield chunk


# ---- round trips ----------------------------------------------------------------------------


def test_put_bytes_round_trips_with_size_type_and_hash(lake: Lake) -> None:
    data = b"ISO-10303-21;\nHEADER;\nENDSEC;\n"
    info = lake.put_bytes("models/3f2a/source.ifc", data, "application/x-step")
    assert info == ObjectInfo("models/3f2a/source.ifc", len(data), "application/x-step", sha256(data))
    assert lake.get_bytes("models/3f2a/source.ifc") == data
    assert lake.stat("models/3f2a/source.ifc") == info


def test_put_file_streams_a_file_from_disk(lake: Lake, tmp_path: Path) -> None:
    path = tmp_path / "photo.jpg"
    path.write_bytes(b"\xff\xd8\xff" + bytes(range(256)) * 100)
    info = lake.put_file("images/1/original.jpg", path, "image/jpeg")
    assert info.sha256 == sha256(path.read_bytes())
    assert lake.get_bytes("images/1/original.jpg") == path.read_bytes()


def test_put_reads_a_seekable_stream_from_its_current_position(lake: Lake) -> None:
    stream = io.BytesIO(b"skipped|kept")
    stream.seek(8)
    info = lake.put("a/b", stream)
    assert (info.size, info.sha256) == (4, sha256(b"kept"))
    assert lake.get_bytes("a/b") == b"kept"


def test_empty_object_round_trips(lake: Lake) -> None:
    info = lake.put_bytes("empty", b"")
    assert (info.size, info.sha256) == (0, sha256(b""))
    assert lake.get_bytes("empty") == b""


def test_default_content_type_is_octet_stream(lake: Lake) -> None:
    lake.put_bytes("blob", b"x")
    assert lake.stat("blob").content_type == "application/octet-stream"  # type: ignore[union-attr]


def test_put_replaces_the_previous_object(lake: Lake) -> None:
    lake.put_bytes("k", b"old content", "text/plain")
    info = lake.put_bytes("k", b"new", "application/json")
    assert lake.get_bytes("k") == b"new"
    assert lake.stat("k") == info == ObjectInfo("k", 3, "application/json", sha256(b"new"))


def test_a_put_that_fails_midway_leaves_the_old_object(lake: Lake) -> None:
    lake.put_bytes("models/1/source.ifc", b"the good version", "application/x-step")
    # The caller's stream failing is the caller's error, passed on as it is (not a LakeError).
    with pytest.raises(ConnectionResetError, match="client went away"):
        lake.put("models/1/source.ifc", FailingStream(10 * MiB), "application/x-step")
    assert lake.get_bytes("models/1/source.ifc") == b"the good version"
    assert [i.key for i in lake.list()] == ["models/1/source.ifc"]


def memory_bound(lake: Lake) -> int:
    """Most Python memory a put may use, whatever the object's size: the filesystem lake copies 1 MiB
    chunks; the minio client buffers one part of a multipart upload and copies of it (it reads one
    byte past the part and slices it off)."""
    if isinstance(lake, FilesystemLake):
        return 4 * MiB
    return 3 * lake.part_size + 2 * MiB  # type: ignore[attr-defined]


def test_a_stream_larger_than_one_s3_part_is_stored_without_holding_it_in_memory(lake: Lake) -> None:
    size = 32 * MiB  # four parts of the S3 lake's 8 MiB, and more than memory_bound() for both lakes
    assert size > memory_bound(lake)
    source = GeneratedStream(size)
    tracemalloc.start()
    try:
        info = lake.put("uploads/big.ifc", source, "application/x-step")
        _, peak = tracemalloc.get_traced_memory()
    finally:
        tracemalloc.stop()
    assert source.remaining == 0
    assert (info.size, info.sha256) == (size, source.digest.hexdigest())
    assert peak < memory_bound(lake), f"peak Python allocation {peak} bytes for a {size}-byte object"
    digest, total = hashlib.sha256(), 0
    for chunk in read_in_chunks(lake, "uploads/big.ifc"):
        digest.update(chunk)
        total += len(chunk)
    assert (total, digest.hexdigest()) == (size, source.digest.hexdigest())
    assert lake.stat("uploads/big.ifc") == info


def test_open_reads_in_pieces(lake: Lake) -> None:
    lake.put_bytes("x", b"0123456789")
    with lake.open("x") as stream:
        assert stream.read(4) == b"0123"
        assert stream.read() == b"456789"
        assert stream.read() == b""


# ---- absence, listing, deletion -----------------------------------------------------------


def test_missing_object_is_none_on_stat_and_not_found_on_open(lake: Lake) -> None:
    assert lake.stat("models/absent") is None
    with pytest.raises(ObjectNotFoundError):
        lake.open("models/absent")
    with pytest.raises(ObjectNotFoundError):
        lake.get_bytes("models/absent")


def test_a_prefix_is_not_an_object(lake: Lake) -> None:
    lake.put_bytes("models/1/source.ifc", b"x")
    assert lake.stat("models/1") is None
    with pytest.raises(ObjectNotFoundError):
        lake.open("models/1")


def test_list_gives_objects_under_a_prefix_in_key_order(lake: Lake) -> None:
    for key in ["models/2/b", "models/10/a", "images/1.jpg", "models/1/z", "models/1/a", "modelsx"]:
        lake.put_bytes(key, key.encode())
    assert [i.key for i in lake.list()] == sorted(
        ["models/2/b", "models/10/a", "images/1.jpg", "models/1/z", "models/1/a", "modelsx"]
    )
    assert [i.key for i in lake.list("models/")] == ["models/1/a", "models/1/z", "models/10/a", "models/2/b"]
    assert [i.key for i in lake.list("models/1")] == ["models/1/a", "models/1/z", "models/10/a"]
    assert [i.key for i in lake.list("models/1/")] == ["models/1/a", "models/1/z"]
    assert list(lake.list("nothing/")) == []
    (info,) = lake.list("images/")
    assert info == ObjectInfo("images/1.jpg", len(b"images/1.jpg"), "application/octet-stream", sha256(b"images/1.jpg"))


def test_stat_and_list_say_when_an_object_was_written(lake: Lake) -> None:
    from datetime import UTC, datetime, timedelta

    before = datetime.now(UTC).replace(microsecond=0) - timedelta(seconds=1)  # S3 dates have whole seconds
    lake.put_bytes("sessions/a.jsonl", b"{}")
    after = datetime.now(UTC) + timedelta(seconds=1)
    (listed,) = lake.list("sessions/")
    for info in (lake.stat("sessions/a.jsonl"), listed):
        assert info.modified is not None and before <= info.modified <= after, info.modified
    time.sleep(1.1)
    lake.put_bytes("sessions/a.jsonl", b"{ }")
    assert lake.stat("sessions/a.jsonl").modified > listed.modified


def test_delete_removes_one_object_and_ignores_an_absent_one(lake: Lake) -> None:
    lake.put_bytes("a/1", b"1")
    lake.put_bytes("a/2", b"2")
    lake.delete("a/1")
    lake.delete("a/1")
    lake.delete("never/was")
    assert [i.key for i in lake.list()] == ["a/2"]


def test_delete_prefix_removes_everything_under_it_and_counts(lake: Lake) -> None:
    for key in ["models/1/source.ifc", "models/1/thumb.png", "models/12/source.ifc", "images/1.jpg"]:
        lake.put_bytes(key, b"x")
    assert lake.delete_prefix("models/1/") == 2
    assert [i.key for i in lake.list()] == ["images/1.jpg", "models/12/source.ifc"]
    assert lake.delete_prefix("models/1/") == 0
    assert lake.delete_prefix("") == 2
    assert list(lake.list()) == []


# ---- keys -------------------------------------------------------------------------------------

BAD_KEYS = [
    "",
    "/etc/passwd",
    "../outside",
    "models/../../outside",
    "models/./x",
    "models//x",
    "models/x/",
    "models\\x",
    "models/x\0y",
    "models/x\ny",
    ".hidden",
    "models/.incoming",
    "models/a b",
    "models/ü",
    "a" * 1025,
    "models/" + "s" * 256,
]


@pytest.mark.parametrize("key", BAD_KEYS, ids=repr)
def test_bad_keys_are_refused_by_every_operation(lake: Lake, key: str) -> None:
    for operation in (
        lambda: lake.put_bytes(key, b"x"),
        lambda: lake.open(key),
        lambda: lake.stat(key),
        lambda: lake.delete(key),
        lambda: lake.url(key),
        lambda: lake.presigned_url(key),
    ):
        with pytest.raises(ValueError):
            operation()
    assert list(lake.list()) == []


@pytest.mark.parametrize("prefix", ["/abs", "../up", "a//b", "a\\b", ".x/"], ids=repr)
def test_bad_prefixes_are_refused(lake: Lake, prefix: str) -> None:
    with pytest.raises(ValueError):
        list(lake.list(prefix))
    with pytest.raises(ValueError):
        lake.delete_prefix(prefix)


def test_every_allowed_character_round_trips_in_a_key(lake: Lake) -> None:
    key = "Models/abc-DEF_0.9~x+y=z@w,v/file.name.ifc"
    lake.put_bytes(key, b"ok")
    assert lake.get_bytes(key) == b"ok"
    assert [i.key for i in lake.list()] == [key]


# ---- URLs -------------------------------------------------------------------------------------


def test_url_names_the_object(lake: Lake) -> None:
    lake.put_bytes("models/1/source.ifc", b"ifc bytes")
    url = lake.url("models/1/source.ifc")
    if isinstance(lake, FilesystemLake):
        parsed = urlparse(url)
        assert parsed.scheme == "file"
        assert Path(url2pathname(parsed.path)).read_bytes() == b"ifc bytes"
    else:
        assert url == f"s3://{lake.bucket}/models/1/source.ifc"  # type: ignore[attr-defined]


def test_presigned_url_serves_the_object_over_http_where_the_lake_can_sign(lake: Lake) -> None:
    lake.put_bytes("images/1.jpg", b"\xff\xd8 jpeg", "image/jpeg")
    url = lake.presigned_url("images/1.jpg", expires_s=300)
    if isinstance(lake, FilesystemLake):
        assert url is None  # the API serves filesystem objects itself
        return
    assert url is not None and url.startswith("http://")
    response = httpx.get(url)
    assert response.status_code == 200
    assert response.content == b"\xff\xd8 jpeg"
    assert response.headers["content-type"] == "image/jpeg"
    tampered = url.replace("images/1.jpg", "images/2.jpg")
    assert httpx.get(tampered).status_code == 403


@pytest.mark.parametrize(
    "content_type", ["", "jpeg", "text/html\r\nX-Injected: 1", "image/jpeg; q", "a b/c", "x/" + "y" * 300], ids=repr
)
def test_a_malformed_content_type_is_refused_and_nothing_is_written(lake: Lake, content_type: str) -> None:
    with pytest.raises(ValueError, match="content type"):
        lake.put_bytes("a", b"x", content_type)
    assert lake.stat("a") is None


def test_content_types_with_parameters_are_kept(lake: Lake) -> None:
    lake.put_bytes("notes.txt", b"ciao", "text/plain; charset=utf-8")
    assert lake.stat("notes.txt").content_type == "text/plain; charset=utf-8"  # type: ignore[union-attr]
