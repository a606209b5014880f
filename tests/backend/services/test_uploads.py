"""The streaming multipart reader: hashing while receiving, the size limit, malformed bodies."""

from __future__ import annotations

import asyncio
import hashlib
from pathlib import Path

import pytest

from campata.services.errors import InvalidUploadError, UploadTooLargeError
from campata.services.uploads import check_ifc_file, receive_multipart

BOUNDARY = "----campata-boundary"
CT = f"multipart/form-data; boundary={BOUNDARY}"


def _part(name: str, value: bytes, filename: str | None = None) -> bytes:
    disp = f'form-data; name="{name}"' + (f'; filename="{filename}"' if filename else "")
    return f"--{BOUNDARY}\r\nContent-Disposition: {disp}\r\n\r\n".encode() + value + b"\r\n"


def _end() -> bytes:
    return f"--{BOUNDARY}--\r\n".encode()


class Body:
    """An async request body in chunks, counting what the reader consumed."""

    def __init__(self, data: bytes, chunk: int = 1000, then: int = 0):
        self.chunks = [data[i:i + chunk] for i in range(0, len(data), chunk)]
        self.then = then  # extra filler chunks of `chunk` bytes after data, inside the file part
        self.consumed = 0

    async def __aiter__(self):
        for c in self.chunks:
            self.consumed += len(c)
            yield c


def _receive(tmp: Path, body: Body, limit: int, content_type: str = CT):
    return asyncio.run(receive_multipart(content_type, body.__aiter__(), tmp, limit))


def test_the_file_is_spooled_and_hashed_while_it_streams_with_the_text_fields(tmp_path: Path) -> None:
    payload = bytes(range(256)) * 400
    data = _part("lat", b"40.86919") + _part("file", payload, "C:\\models\\bridge.ifc") + _part("lon", b"14.2") + _end()
    got = _receive(tmp_path, Body(data, chunk=777), limit=10**6)
    assert got.sha256 == hashlib.sha256(payload).hexdigest()
    assert got.size_bytes == len(payload) and got.path.read_bytes() == payload
    assert got.fields == {"lat": "40.86919", "lon": "14.2"}
    assert got.filename == "bridge.ifc"  # python-multipart keeps the last path segment
    got.discard()
    assert list(tmp_path.iterdir()) == []


def test_reading_stops_at_the_limit_and_removes_the_partial_file(tmp_path: Path) -> None:
    data = _part("file", b"x" * 1_000_000, "big.ifc") + _end()
    body = Body(data, chunk=10_000)
    with pytest.raises(UploadTooLargeError, match="upload limit of 50000 bytes"):
        _receive(tmp_path, body, limit=50_000)
    assert body.consumed < 100_000  # stopped after the chunk that crossed the limit
    assert list(tmp_path.iterdir()) == []


@pytest.mark.parametrize(
    "data, words",
    [
        (_part("lat", b"1") + _end(), "has no file"),
        (_part("file", b"a", "a.ifc") + _part("file", b"b", "b.ifc") + _end(), "one IFC file per upload"),
        (_part("picture", b"a", "a.ifc") + _end(), "unexpected file part 'picture'"),
        (_part("name", b"n" * 70_000) + _part("file", b"a", "a.ifc") + _end(), "longer than"),
        (_part("lat", b"1") + _part("lat", b"2") + _part("file", b"a", "a.ifc") + _end(), "'lat' is sent twice"),
    ],
)
def test_malformed_forms_are_refused_and_leave_nothing(tmp_path: Path, data: bytes, words: str) -> None:
    with pytest.raises(InvalidUploadError, match=words):
        _receive(tmp_path, Body(data), limit=10**6)
    assert list(tmp_path.iterdir()) == []


def test_a_body_that_is_not_multipart_is_refused(tmp_path: Path) -> None:
    with pytest.raises(InvalidUploadError, match="multipart/form-data"):
        _receive(tmp_path, Body(b"{}"), limit=100, content_type="application/json")


def test_check_ifc_file_reads_the_declared_schema_of_real_files(shared_data: Path) -> None:
    ifc = shared_data / "ifc"
    assert check_ifc_file(ifc / "web-ifc-buildings/Office_A_20110811.ifc") == "IFC2X3"
    assert check_ifc_file(ifc / "web-ifc-buildings/IfcOpenHouse_IFC4.ifc") == "IFC4"
    assert check_ifc_file(ifc / "civilx64-ifc4x3-infra/Column_LR.ifc") == "IFC4X3_ADD2"


def test_the_upload_check_and_the_converter_accept_the_same_schemas(tmp_path: Path) -> None:
    from campata.ifc.errors import UnsupportedSchemaError
    from campata.ifc.reader import check_ifc_file as converter_check

    def spf(schema: str) -> Path:
        path = tmp_path / f"{schema}.ifc"
        path.write_text(f"ISO-10303-21;\nHEADER;\nFILE_SCHEMA(('{schema}'));\nENDSEC;\nDATA;\nENDSEC;\n"
                        "END-ISO-10303-21;\n")
        return path

    for schema in ("IFC2X3", "IFC4", "IFC4X3_ADD2"):
        assert check_ifc_file(spf(schema)) == converter_check(spf(schema)) == schema
    # ifcopenshell has no schema named plain IFC4X3 (it writes IFC 4.3 files as IFC4X3_ADD2): refused
    # at upload, not later by the parsing job.
    for schema in ("IFC4X3", "IFC4X3_RC2", "IFC2X9"):
        with pytest.raises(UnsupportedSchemaError):
            check_ifc_file(spf(schema))
        with pytest.raises(UnsupportedSchemaError):
            converter_check(spf(schema))
