"""The S3 data lake: objects in one bucket of any S3 API, through the ``minio`` client.

Tested against a real MinIO server; the calls are plain S3 (PutObject/multipart upload, CopyObject,
HeadObject, GetObject, ListObjectsV2, DeleteObjects, presigned GET), so AWS S3, Ceph RGW, Garage or
SeaweedFS serve as well. The bucket is created when missing.

Writes stream (never read whole into memory) and record the content's SHA-256 as the object
metadata ``x-amz-meta-sha256``. S3 takes metadata before the body, so:

* a seekable stream (a file, an upload spooled to disk) is hashed in a first pass, rewound, and sent
  with its length and hash in one PutObject or multipart upload;
* a stream of unknown length is sent as a multipart upload (``part_size`` bytes per part, at least
  5 MiB as S3 requires) to a staging key under ``.incoming/``, hashed on the way, then copied
  server-side to its key with the hash (CopyObject, multipart copy past 5 GiB) and the staging
  object removed.

Parts go one at a time (``num_parallel_uploads=1``): the client's parallel mode queues parts
without bound when the stream is faster than the network, so memory would grow with the object; one
at a time, a put holds about three parts in memory (the part, the client's copies of it) whatever
the object's size.

Either way the key receives the complete object in one step: readers see the old object or the new
one. Staging keys start with a dot, which :mod:`.keys` never accepts, so they never appear in
:meth:`S3Lake.list`; a process killed mid-upload may leave one behind (a bucket lifecycle rule on
``.incoming/`` removes them).
"""

from __future__ import annotations

import io
import uuid
from collections.abc import Iterator
from datetime import timedelta
from typing import BinaryIO, NoReturn

import urllib3
from minio import Minio
from minio.commonconfig import REPLACE, CopySource
from minio.deleteobjects import DeleteObject
from minio.error import MinioException, S3Error

from ._streams import HashingReader, SourceReadError
from .base import Lake, LakeError, LakeFullError, ObjectInfo, ObjectNotFoundError
from .keys import validate_content_type, validate_key, validate_prefix

MIN_PART_SIZE = 5 * 1024 * 1024
"""S3's smallest part of a multipart upload (all parts but the last)."""
DEFAULT_PART_SIZE = 8 * 1024 * 1024
SHA256_METADATA = "sha256"
"""User metadata name: sent as ``x-amz-meta-sha256``."""
STAGING_PREFIX = ".incoming/"
_NOT_FOUND_CODES = {"NoSuchKey", "NoSuchObject", "NotFound"}
_READ_BUFFER_BYTES = 1024 * 1024


STORAGE_FULL_CODES = ("XMinioStorageFull", "QuotaExceeded", "XMinioAdminBucketQuotaExceeded")
"""S3 error codes of a server (MinIO's, or a quota) with no room for the write."""

PING_TIMEOUT_S = 2.0
"""How long :meth:`S3Lake.ping` waits for the server (connect, then answer)."""


class S3Lake(Lake):
    """Objects in ``bucket`` of the S3 API at ``endpoint`` (``host:port``, no scheme)."""

    presigns_urls = True

    def __init__(
        self,
        endpoint: str,
        access_key: str,
        secret_key: str,
        bucket: str,
        secure: bool = True,
        region: str = "us-east-1",
        *,
        part_size: int = DEFAULT_PART_SIZE,
        connect_timeout_s: float = 5.0,
        read_timeout_s: float = 60.0,
    ) -> None:
        if part_size < MIN_PART_SIZE:
            raise ValueError(f"part_size must be at least {MIN_PART_SIZE} bytes (S3 minimum), not {part_size}")
        self.endpoint = endpoint
        self.bucket = bucket
        self.part_size = part_size
        http = urllib3.PoolManager(
            maxsize=4,
            timeout=urllib3.Timeout(connect=connect_timeout_s, read=read_timeout_s),
            retries=urllib3.Retry(total=2, backoff_factor=0.2, status_forcelist=(500, 502, 503, 504)),
        )
        try:
            self._client = Minio(
                endpoint, access_key=access_key, secret_key=secret_key, secure=secure, region=region, http_client=http
            )
        except ValueError as error:
            raise LakeError(f"invalid S3 endpoint {endpoint!r}: {error}") from error
        # Health checks go through a client of their own that gives up quickly: a frozen server
        # (accepting connections, answering nothing) is then reported within PING_TIMEOUT_S.
        self._ping_client = Minio(
            endpoint, access_key=access_key, secret_key=secret_key, secure=secure, region=region,
            http_client=urllib3.PoolManager(maxsize=1, timeout=urllib3.Timeout(connect=PING_TIMEOUT_S,
                                                                               read=PING_TIMEOUT_S), retries=False),
        )
        self._region = region
        self._ensure_bucket()

    def _ensure_bucket(self) -> None:
        try:
            if not self._client.bucket_exists(self.bucket):
                self._client.make_bucket(self.bucket, location=self._region)
        except S3Error as error:
            if error.code not in ("BucketAlreadyOwnedByYou", "BucketAlreadyExists"):
                self._fail("creating the bucket", error)
        except (MinioException, urllib3.exceptions.HTTPError, OSError, ValueError) as error:
            self._fail("creating the bucket", error)

    # ---- writes ---------------------------------------------------------------------------------

    def put(self, key: str, data: BinaryIO, content_type: str = "application/octet-stream") -> ObjectInfo:
        validate_key(key)
        validate_content_type(content_type)
        length = _remaining_length(data)
        try:
            if length is not None:
                return self._put_known_length(key, data, length, content_type)
            return self._put_streamed(key, data, content_type)
        except SourceReadError as error:
            raise error.original from None  # the caller's stream failed, not the lake
        except (MinioException, urllib3.exceptions.HTTPError, OSError, ValueError) as error:
            self._fail(f"writing {key!r}", error)

    def _put_known_length(self, key: str, data: BinaryIO, length: int, content_type: str) -> ObjectInfo:
        start = data.tell()
        first_pass = HashingReader(data)
        while first_pass.read(_READ_BUFFER_BYTES):
            pass
        data.seek(start)
        sha256 = first_pass.digest.hexdigest()
        self._client.put_object(
            self.bucket,
            key,
            HashingReader(data),  # for its error handling; the hash is known already
            length,
            content_type=content_type,
            metadata={SHA256_METADATA: sha256},
            part_size=self.part_size,
            num_parallel_uploads=1,
        )
        return ObjectInfo(key=key, size=length, content_type=content_type, sha256=sha256)

    def _put_streamed(self, key: str, data: BinaryIO, content_type: str) -> ObjectInfo:
        staging = f"{STAGING_PREFIX}{uuid.uuid4().hex}"
        reader = HashingReader(data)
        try:
            self._client.put_object(
                self.bucket,
                staging,
                reader,
                -1,
                content_type=content_type,
                part_size=self.part_size,
                num_parallel_uploads=1,
            )
            sha256 = reader.digest.hexdigest()
            self._client.copy_object(
                self.bucket,
                key,
                CopySource(self.bucket, staging),
                metadata={"Content-Type": content_type, SHA256_METADATA: sha256},
                metadata_directive=REPLACE,
            )
        finally:
            try:
                self._client.remove_object(self.bucket, staging)
            except (MinioException, urllib3.exceptions.HTTPError, OSError):
                pass  # the lake is failing already: the caller gets that error; the staging key stays
        return ObjectInfo(key=key, size=reader.size, content_type=content_type, sha256=sha256)

    def delete(self, key: str) -> None:
        validate_key(key)
        try:
            self._client.remove_object(self.bucket, key)
        except (MinioException, urllib3.exceptions.HTTPError, OSError) as error:
            self._fail(f"deleting {key!r}", error)

    def delete_prefix(self, prefix: str) -> int:
        validate_prefix(prefix)
        return self._delete_listed(prefix, include_staging=False)

    def _delete_listed(self, prefix: str, *, include_staging: bool) -> int:
        try:
            keys = [
                obj.object_name
                for obj in self._client.list_objects(self.bucket, prefix=prefix or None, recursive=True)
                if obj.object_name is not None and (include_staging or not obj.object_name.startswith("."))
            ]
            errors = list(self._client.remove_objects(self.bucket, (DeleteObject(k) for k in keys)))
        except (MinioException, urllib3.exceptions.HTTPError, OSError) as error:
            self._fail(f"deleting objects under {prefix!r}", error)
        if errors:
            first = errors[0]
            raise LakeError(f"{len(errors)} objects under {prefix!r} were not deleted, e.g. {first.name!r}: {first.message}")
        return len(keys)

    def remove_bucket(self) -> None:
        """Delete every object, staging ones included, and the bucket itself (test and teardown use)."""
        self._delete_listed("", include_staging=True)
        try:
            self._client.remove_bucket(self.bucket)
        except (MinioException, urllib3.exceptions.HTTPError, OSError) as error:
            self._fail("removing the bucket", error)

    # ---- reads ----------------------------------------------------------------------------------

    def open(self, key: str) -> BinaryIO:
        validate_key(key)
        try:
            response = self._client.get_object(self.bucket, key)
        except S3Error as error:
            if error.code in _NOT_FOUND_CODES:
                raise ObjectNotFoundError(key) from None
            self._fail(f"reading {key!r}", error)
        except (MinioException, urllib3.exceptions.HTTPError, OSError) as error:
            self._fail(f"reading {key!r}", error)
        return io.BufferedReader(_ResponseStream(response), buffer_size=_READ_BUFFER_BYTES)  # type: ignore[return-value]

    def stat(self, key: str) -> ObjectInfo | None:
        validate_key(key)
        try:
            obj = self._client.stat_object(self.bucket, key)
        except S3Error as error:
            if error.code in _NOT_FOUND_CODES:
                return None
            self._fail(f"reading {key!r}", error)
        except (MinioException, urllib3.exceptions.HTTPError, OSError) as error:
            self._fail(f"reading {key!r}", error)
        return ObjectInfo(
            key=key,
            size=int(obj.size or 0),
            content_type=obj.content_type or "application/octet-stream",
            sha256=_metadata_value(obj.metadata, SHA256_METADATA),
            modified=obj.last_modified,
        )

    def list(self, prefix: str = "") -> Iterator[ObjectInfo]:
        validate_prefix(prefix)
        try:
            # include_user_meta is a MinIO extension; other servers ignore it and each object is HEADed.
            listed = list(
                self._client.list_objects(self.bucket, prefix=prefix or None, recursive=True, include_user_meta=True)
            )
        except (MinioException, urllib3.exceptions.HTTPError, OSError) as error:
            self._fail(f"listing {prefix!r}", error)
        infos = []
        for obj in listed:
            name = obj.object_name
            if name is None or name.startswith("."):
                continue
            content_type = _metadata_value(obj.metadata, "content-type")
            if obj.metadata and content_type:
                infos.append(
                    ObjectInfo(
                        key=name,
                        size=int(obj.size or 0),
                        content_type=content_type,
                        sha256=_metadata_value(obj.metadata, SHA256_METADATA),
                        modified=obj.last_modified,
                    )
                )
            else:
                info = self.stat(name)
                if info is not None:
                    infos.append(info)
        infos.sort(key=lambda info: info.key)
        return iter(infos)

    def url(self, key: str) -> str:
        validate_key(key)
        return f"s3://{self.bucket}/{key}"

    def presigned_url(self, key: str, expires_s: int = 3600) -> str | None:
        validate_key(key)
        if not 1 <= expires_s <= 7 * 24 * 3600:
            raise ValueError(f"expires_s must be between 1 s and 7 days (S3 Signature V4 limit), not {expires_s}")
        try:
            return self._client.presigned_get_object(self.bucket, key, expires=timedelta(seconds=expires_s))
        except (MinioException, urllib3.exceptions.HTTPError, OSError) as error:
            self._fail(f"signing a URL for {key!r}", error)

    def ping(self) -> None:
        try:
            self._ping_client.bucket_exists(self.bucket)
        except (MinioException, urllib3.exceptions.HTTPError, OSError) as error:
            self._fail("reaching the lake", error)

    def _fail(self, action: str, error: BaseException) -> NoReturn:
        detail = f"{error.code}: {error.message}" if isinstance(error, S3Error) else f"{type(error).__name__}: {error}"
        if isinstance(error, S3Error) and error.code in STORAGE_FULL_CODES:
            raise LakeFullError(f"S3 lake {self.endpoint}/{self.bucket} is full: {action} failed ({detail})") from error
        raise LakeError(f"S3 lake {self.endpoint}/{self.bucket}: {action} failed ({detail})") from error


class _ResponseStream(io.RawIOBase):
    """A GetObject body as a raw stream that gives its connection back to the pool on close."""

    def __init__(self, response: urllib3.BaseHTTPResponse) -> None:
        self._response = response

    def readable(self) -> bool:
        return True

    def readinto(self, buffer: bytearray | memoryview) -> int:  # type: ignore[override]
        try:
            return self._response.readinto(buffer)
        except (urllib3.exceptions.HTTPError, OSError) as error:
            raise LakeError(f"reading an object from S3 failed: {error}") from error

    def close(self) -> None:
        if not self.closed:
            self._response.close()
            self._response.release_conn()
        super().close()


def _remaining_length(data: BinaryIO) -> int | None:
    """Bytes left in a seekable stream, or None when it cannot tell (pipes, sockets, generators)."""
    try:
        if not data.seekable():
            return None
        start = data.tell()
        end = data.seek(0, io.SEEK_END)
        data.seek(start)
        return end - start
    except (AttributeError, OSError, ValueError):
        return None


def _metadata_value(metadata: object, name: str) -> str | None:
    """A metadata value by name, case-insensitively, with or without the ``x-amz-meta-`` prefix."""
    if not metadata:
        return None
    wanted = {name.lower(), f"x-amz-meta-{name.lower()}"}
    for key, value in dict(metadata).items():  # type: ignore[call-overload]
        if str(key).lower() in wanted:
            return value[0] if isinstance(value, list) else str(value)
    return None
