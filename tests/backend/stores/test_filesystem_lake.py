"""Behaviour specific to the filesystem lake: its directory layout, leftovers, and a root it cannot use."""

from __future__ import annotations

import hashlib
import os
from pathlib import Path

import pytest

from campata.stores.lake.base import LakeError
from campata.stores.lake.filesystem import FilesystemLake


def test_objects_are_plain_files_under_the_root(fs_lake: FilesystemLake) -> None:
    fs_lake.put_bytes("models/1/source.ifc", b"ISO-10303-21;")
    assert (fs_lake.root / "objects" / "models" / "1" / "source.ifc").read_bytes() == b"ISO-10303-21;"
    assert fs_lake.url("models/1/source.ifc") == (fs_lake.root / "objects/models/1/source.ifc").as_uri()


def test_no_temporary_files_are_left_after_puts_good_or_failed(fs_lake: FilesystemLake) -> None:
    class Failing:
        def read(self, size: int = -1) -> bytes:
            raise ConnectionResetError("gone")

    fs_lake.put_bytes("a", b"1")
    with pytest.raises(ConnectionResetError):
        fs_lake.put("b", Failing())  # type: ignore[arg-type]
    assert list((fs_lake.root / "tmp").iterdir()) == []
    assert fs_lake.stat("b") is None


def test_deleting_removes_emptied_folders(fs_lake: FilesystemLake) -> None:
    fs_lake.put_bytes("models/1/deep/file", b"x")
    fs_lake.delete("models/1/deep/file")
    assert list((fs_lake.root / "objects").iterdir()) == []
    assert list((fs_lake.root / "meta").iterdir()) == []


def test_a_key_cannot_be_both_an_object_and_a_folder(fs_lake: FilesystemLake) -> None:
    fs_lake.put_bytes("models/1", b"x")
    with pytest.raises(ValueError, match="is an object"):
        fs_lake.put_bytes("models/1/source.ifc", b"y")
    fs_lake.put_bytes("images/1/a.jpg", b"z")
    with pytest.raises(ValueError, match="other objects"):
        fs_lake.put_bytes("images/1", b"w")


def test_bytes_replaced_behind_the_metadata_report_no_hash(fs_lake: FilesystemLake) -> None:
    # The state a crash between the two renames of a put leaves: new bytes, metadata of the old ones.
    fs_lake.put_bytes("k", b"old", "text/plain")
    path = fs_lake.root / "objects" / "k"
    replacement = path.with_name("k.new")
    replacement.write_bytes(b"newer")
    os.replace(replacement, path)
    info = fs_lake.stat("k")
    assert info is not None
    assert (info.size, info.content_type, info.sha256) == (5, "application/octet-stream", None)
    assert fs_lake.get_bytes("k") == b"newer"


def test_the_hash_is_that_of_the_stored_bytes(fs_lake: FilesystemLake) -> None:
    data = os.urandom(3 * 1024 * 1024 + 17)
    info = fs_lake.put_bytes("r", data)
    assert info.sha256 == hashlib.sha256((fs_lake.root / "objects" / "r").read_bytes()).hexdigest()


def test_a_root_that_is_a_file_raises_lake_error(tmp_path: Path) -> None:
    (tmp_path / "lake").write_text("not a directory")
    with pytest.raises(LakeError):
        FilesystemLake(tmp_path / "lake")


def test_a_lake_that_cannot_write_raises_lake_error(tmp_path: Path) -> None:
    lake = FilesystemLake(tmp_path / "lake")
    (tmp_path / "lake" / "tmp").rmdir()
    (tmp_path / "lake" / "tmp").write_text("in the way")  # writes in progress have nowhere to go
    with pytest.raises(LakeError, match="cannot write"):
        lake.put_bytes("a", b"x")
    assert lake.stat("a") is None


def test_ping_fails_when_the_root_is_gone(tmp_path: Path) -> None:
    lake = FilesystemLake(tmp_path / "lake")
    lake.ping()
    for directory in ("objects", "meta", "tmp"):
        (tmp_path / "lake" / directory).rmdir()
    with pytest.raises(LakeError):
        lake.ping()
