"""The filesystem data lake: objects as plain files under one directory, the default.

Layout under ``root``: ``objects/<key>`` holds each object's bytes exactly (so :meth:`url` is a
``file://`` URI any tool can open), ``meta/<key>.json`` its content type, size and SHA-256, and
``tmp/`` the writes in progress.

A write streams into ``tmp/`` while hashing, is fsynced, and is moved into place with
``os.replace``: readers see the old bytes or the new bytes, never a part. The metadata file follows
the same way and records the inode of the bytes it describes; when a reader finds a metadata file
that does not describe the current bytes (the instant between the two renames, or a crash there), it
reports the object's real size with type ``application/octet-stream`` and no hash.
"""

from __future__ import annotations

import contextlib
import errno
import json
import os
import tempfile
from collections.abc import Iterator
from datetime import UTC, datetime
from pathlib import Path
from typing import BinaryIO

from campata.owners import file_tag, remove_dead_temporaries

from ._streams import HashingReader, SourceReadError
from .base import Lake, LakeError, LakeFullError, ObjectInfo, ObjectNotFoundError
from .keys import validate_content_type, validate_key, validate_prefix

CHUNK_BYTES = 1024 * 1024
DEFAULT_CONTENT_TYPE = "application/octet-stream"


class FilesystemLake(Lake):
    """Objects under ``root`` (created if missing)."""

    def __init__(self, root: Path) -> None:
        self.root = Path(root).resolve()
        self._objects = self.root / "objects"
        self._meta = self.root / "meta"
        self._tmp = self.root / "tmp"
        try:
            for directory in (self._objects, self._meta, self._tmp):
                directory.mkdir(parents=True, exist_ok=True)
        except OSError as error:
            raise LakeError(f"cannot create the lake directory {self.root}: {error}") from error

    def remove_dead_writes(self) -> list[str]:
        """Remove the partial writes in ``tmp/`` of processes that died mid-write (start-up)."""
        return remove_dead_temporaries(self._tmp, ("put-", "meta-"))

    # ---- writes ---------------------------------------------------------------------------------

    def put(self, key: str, data: BinaryIO, content_type: str = DEFAULT_CONTENT_TYPE) -> ObjectInfo:
        validate_key(key)
        validate_content_type(content_type)
        target = self._objects / key
        self._check_no_clash(key, target)
        reader = HashingReader(data)
        try:
            fd, tmp_name = tempfile.mkstemp(dir=self._tmp, prefix=f"put-p{file_tag()}-")
        except OSError as error:  # even a new empty file needs room: a full disk may refuse it
            raise self._write_error(key, error) from error
        tmp = Path(tmp_name)
        try:
            with os.fdopen(fd, "wb") as out:
                while chunk := reader.read(CHUNK_BYTES):
                    out.write(chunk)
                out.flush()
                os.fsync(out.fileno())
                inode = os.fstat(out.fileno()).st_ino
            target.parent.mkdir(parents=True, exist_ok=True)
            os.replace(tmp, target)
            _fsync_dir(target.parent)
            info = ObjectInfo(key=key, size=reader.size, content_type=content_type, sha256=reader.digest.hexdigest())
            self._write_meta(key, info, inode)
        except SourceReadError as error:
            tmp.unlink(missing_ok=True)
            raise error.original from None  # the caller's stream failed, not the lake
        except OSError as error:
            tmp.unlink(missing_ok=True)
            raise self._write_error(key, error) from error
        except BaseException:
            tmp.unlink(missing_ok=True)
            raise
        return info

    def _write_error(self, key: str, error: OSError) -> LakeError:
        if error.errno in (errno.ENOSPC, errno.EDQUOT):
            return LakeFullError(f"the lake at {self.root} is full: writing {key!r} failed ({error.strerror})")
        return LakeError(f"cannot write {key!r} to the lake at {self.root}: {error}")

    def _check_no_clash(self, key: str, target: Path) -> None:
        """A key cannot also be a prefix of other keys here (a file cannot be a directory)."""
        if target.is_dir():
            raise ValueError(f"invalid object key {key!r}: other objects are stored under {key + '/'!r}")
        for parent in target.relative_to(self._objects).parents:
            if parent != Path(".") and (self._objects / parent).is_file():
                raise ValueError(f"invalid object key {key!r}: {parent.as_posix()!r} is an object, not a folder")

    def _write_meta(self, key: str, info: ObjectInfo, inode: int) -> None:
        meta_path = self._meta_path(key)
        meta_path.parent.mkdir(parents=True, exist_ok=True)
        record = {"content_type": info.content_type, "size": info.size, "sha256": info.sha256, "inode": inode}
        fd, tmp_name = tempfile.mkstemp(dir=self._tmp, prefix=f"meta-p{file_tag()}-")
        try:
            with os.fdopen(fd, "w", encoding="utf-8") as out:
                json.dump(record, out)
                out.flush()
                os.fsync(out.fileno())
            os.replace(tmp_name, meta_path)
        except BaseException:  # a full disk fails the write: leave no partial metadata in tmp/
            Path(tmp_name).unlink(missing_ok=True)
            raise
        _fsync_dir(meta_path.parent)

    def delete(self, key: str) -> None:
        validate_key(key)
        try:
            for path, root in ((self._objects / key, self._objects), (self._meta_path(key), self._meta)):
                if path.is_file():
                    path.unlink(missing_ok=True)
                    _prune_empty_parents(path.parent, root)
        except OSError as error:
            raise LakeError(f"deleting {key!r} from the lake failed: {error}") from error

    def delete_prefix(self, prefix: str) -> int:
        count = 0
        for info in list(self.list(prefix)):
            self.delete(info.key)
            count += 1
        return count

    # ---- reads ----------------------------------------------------------------------------------

    def open(self, key: str) -> BinaryIO:
        validate_key(key)
        try:
            return open(self._objects / key, "rb")  # noqa: SIM115 - the caller closes it
        except (FileNotFoundError, IsADirectoryError, NotADirectoryError):
            raise ObjectNotFoundError(key) from None
        except OSError as error:
            raise LakeError(f"reading {key!r} from the lake failed: {error}") from error

    def stat(self, key: str) -> ObjectInfo | None:
        validate_key(key)
        return self._stat(key)

    def _stat(self, key: str) -> ObjectInfo | None:
        try:
            st = os.stat(self._objects / key)
        except (FileNotFoundError, NotADirectoryError):
            return None
        except OSError as error:
            raise LakeError(f"reading {key!r} from the lake failed: {error}") from error
        if not os.path.isfile(self._objects / key):
            return None
        record: dict = {}
        with contextlib.suppress(OSError, ValueError):
            record = json.loads(self._meta_path(key).read_text(encoding="utf-8"))
        modified = datetime.fromtimestamp(st.st_mtime, UTC)
        if record.get("inode") == st.st_ino and record.get("size") == st.st_size:
            return ObjectInfo(key=key, size=st.st_size, content_type=record["content_type"], sha256=record["sha256"],
                              modified=modified)
        return ObjectInfo(key=key, size=st.st_size, content_type=DEFAULT_CONTENT_TYPE, sha256=None, modified=modified)

    def list(self, prefix: str = "") -> Iterator[ObjectInfo]:
        validate_prefix(prefix)
        # Walk only the deepest folder the prefix names; filter the rest by string prefix.
        folder = self._objects / prefix.rpartition("/")[0] if "/" in prefix else self._objects
        if not folder.is_dir():
            return iter(())
        keys = []
        for directory, _dirs, files in os.walk(folder):
            base = Path(directory).relative_to(self._objects).as_posix()
            for name in files:
                key = name if base == "." else f"{base}/{name}"
                if key.startswith(prefix):
                    keys.append(key)
        keys.sort()
        return (info for info in (self._stat(key) for key in keys) if info is not None)

    def url(self, key: str) -> str:
        validate_key(key)
        return (self._objects / key).as_uri()

    def presigned_url(self, key: str, expires_s: int = 3600) -> str | None:
        validate_key(key)
        return None

    def ping(self) -> None:
        if not (self._objects.is_dir() and os.access(self._objects, os.W_OK)):
            raise LakeError(f"the lake directory {self._objects} is missing or not writable")

    def _meta_path(self, key: str) -> Path:
        return self._meta / f"{key}.json"


def _fsync_dir(directory: Path) -> None:
    fd = os.open(directory, os.O_RDONLY)
    try:
        os.fsync(fd)
    finally:
        os.close(fd)


def _prune_empty_parents(directory: Path, root: Path) -> None:
    while directory != root and directory.is_relative_to(root):
        try:
            directory.rmdir()
        except OSError:
            return
        directory = directory.parent
