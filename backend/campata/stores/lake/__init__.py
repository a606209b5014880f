"""The data lake: :class:`Lake` and the factory that opens the configured one.

``settings.lake == "file"`` keeps objects under ``settings.lake_dir`` (the default); ``"s3"`` uses
the S3 API at ``settings.s3_endpoint`` through the ``minio`` client.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

from .base import Lake, LakeError, ObjectInfo, ObjectNotFoundError

if TYPE_CHECKING:
    from campata.config import Settings


def open_lake(settings: Settings) -> Lake:
    """The data lake ``settings`` describe."""
    if settings.lake == "file":
        from .filesystem import FilesystemLake

        return FilesystemLake(settings.lake_dir)
    if settings.lake == "s3":
        from .s3 import S3Lake

        if not settings.s3_endpoint:
            raise LakeError("CAMPATA_LAKE=s3 needs CAMPATA_S3_ENDPOINT (host:port, no scheme)")
        return S3Lake(
            settings.s3_endpoint,
            settings.s3_access_key,
            settings.s3_secret_key,
            settings.s3_bucket,
            secure=settings.s3_secure,
            region=settings.s3_region,
        )
    raise LakeError(f"unknown lake kind {settings.lake!r} (expected 'file' or 's3')")


__all__ = ["Lake", "LakeError", "ObjectInfo", "ObjectNotFoundError", "open_lake"]
