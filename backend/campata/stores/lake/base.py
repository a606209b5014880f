"""The data lake interface: binary objects (IFC files, photos, thumbnails) under string keys.

Two implementations share it: :mod:`campata.stores.lake.filesystem` (a directory, the default) and
:mod:`campata.stores.lake.s3` (any S3 API through the ``minio`` client, tested against a real MinIO
server). Graph rows point to lake objects by :meth:`Lake.url`.

Keys are relative POSIX paths of safe characters (``models/<id>/source.ifc``); implementations reject
anything else (``..``, absolute paths, empty segments) with ``ValueError``.
"""

from __future__ import annotations

from abc import ABC, abstractmethod
from collections.abc import Iterator
from dataclasses import dataclass, field
from datetime import datetime
from pathlib import Path
from typing import BinaryIO


class LakeError(Exception):
    """The lake failed or is unreachable (maps to 503: retryable)."""


class LakeFullError(LakeError):
    """The lake has no room for the write (a full disk or quota, ``XMinioStorageFull``); maps to
    507: retry once space is freed."""


class ObjectNotFoundError(KeyError):
    """No object under that key (maps to 404)."""


@dataclass(frozen=True)
class ObjectInfo:
    key: str
    size: int
    content_type: str
    sha256: str | None = None
    """Hex SHA-256 of the content when the writer computed it (``put`` always does)."""
    modified: datetime | None = field(default=None, compare=False)
    """When the object was last written (UTC), as :meth:`Lake.stat` and :meth:`Lake.list` read it
    from the store; None from ``put``. Not part of equality: it says when, not what."""


class Lake(ABC):
    presigns_urls: bool = False
    """Whether :meth:`presigned_url` gives URLs (S3) or always None (the API serves the objects):
    a caller listing many objects asks once instead of once per key."""

    @abstractmethod
    def put(self, key: str, data: BinaryIO, content_type: str = "application/octet-stream") -> ObjectInfo:
        """Store a stream under ``key`` (streamed, never read whole into memory), replacing any
        previous object. Atomic: readers see the old object or the new one, never a partial one."""

    def put_bytes(self, key: str, data: bytes, content_type: str = "application/octet-stream") -> ObjectInfo:
        import io

        return self.put(key, io.BytesIO(data), content_type)

    def put_file(self, key: str, path: Path, content_type: str = "application/octet-stream") -> ObjectInfo:
        with open(path, "rb") as f:
            return self.put(key, f, content_type)

    @abstractmethod
    def open(self, key: str) -> BinaryIO:
        """A readable stream of the object; raises ObjectNotFoundError. Caller closes it."""

    def get_bytes(self, key: str) -> bytes:
        with self.open(key) as f:
            return f.read()

    @abstractmethod
    def stat(self, key: str) -> ObjectInfo | None:
        """Size and type of the object, or None when absent."""

    @abstractmethod
    def delete(self, key: str) -> None:
        """Remove one object; no error when absent."""

    @abstractmethod
    def delete_prefix(self, prefix: str) -> int:
        """Remove every object whose key starts with ``prefix``; returns how many."""

    @abstractmethod
    def list(self, prefix: str = "") -> Iterator[ObjectInfo]:
        """Objects whose key starts with ``prefix``, in key order."""

    @abstractmethod
    def url(self, key: str) -> str:
        """The object's canonical URL for graph rows: ``file:///...`` or ``s3://bucket/key``."""

    @abstractmethod
    def presigned_url(self, key: str, expires_s: int = 3600) -> str | None:
        """A time-limited HTTP GET URL when the lake can give one (S3), else None (the API serves it)."""

    def ping(self) -> None:  # noqa: B027 - optional hook
        """Raise LakeError when the lake is unreachable."""

    def remove_dead_writes(self) -> list[str]:
        """Remove what writes of processes that died left in the lake's scratch space (start-up);
        the names removed. Nothing to do for a lake whose writes are atomic on the server (S3)."""
        return []
