"""The lake's disk fills up during photo uploads (a real tmpfs of a few megabytes under the
filesystem lake, or under a real MinIO server's drive): each refused upload answers 507 saying the
lake is full and leaves nothing behind; once the disk is grown the same uploads succeed; fsck is
clean throughout and every acknowledged photo is in place."""

from __future__ import annotations

import contextlib
import hashlib
import os
import uuid
import subprocess
import time
from pathlib import Path

import pytest
from fastapi.testclient import TestClient

from campata.auth.roles import Role
from campata.auth.testing import bearer, create_user_with_token
from campata.main import create_app
from campata.platform import open_platform
from campata.services import fsck
from campata.services.images import image_store
from tests.backend.images.conftest import gps_exif, jpeg_bytes
from tests.backend.servers import minio_server
from tests.backend.services.helpers import settings_for


@contextlib.contextmanager
def _small_disk(mount_point: Path, size: str):
    """A tmpfs of ``size`` mounted at ``mount_point`` (root only: mount(8)); unmounted on exit."""
    mount_point.mkdir(parents=True, exist_ok=True)
    r = subprocess.run(["mount", "-t", "tmpfs", "-o", f"size={size}", "tmpfs", str(mount_point)], capture_output=True,
                       text=True)
    if r.returncode != 0:
        pytest.skip(f"cannot mount a small tmpfs for the lake here: {r.stderr.strip()}")
    try:
        yield mount_point
    finally:
        subprocess.run(["umount", "-l", str(mount_point)], check=False)


@pytest.fixture
def small_lake_disk(tmp_path: Path):
    """A 3 MiB tmpfs where the platform's lake lives."""
    with _small_disk(tmp_path / "data" / "lake", "3m") as mount_point:
        yield mount_point


def _photo(n: int) -> bytes:
    """About 400 KB of noise-like pixels: a few fill the small disk."""
    import io
    import random

    from PIL import Image

    rng = random.Random(n)
    image = Image.frombytes("RGB", (640, 480), rng.randbytes(640 * 480 * 3))
    out = io.BytesIO()
    image.save(out, format="JPEG", quality=95, exif=gps_exif(alt=(n, 1)))
    return out.getvalue()


def _state_is_clean(settings, acknowledged: dict[str, bytes]) -> None:
    p = open_platform(settings, start_jobs=False, recover=False, upgrade_graphs=False)
    try:
        assert fsck.check(p).clean, fsck.check(p).problems
        store = image_store(p)
        assert store.known_hashes() == set(acknowledged)
        for sha in acknowledged:
            assert hashlib.sha256(p.lake.get_bytes(store.get(sha).original_key)).hexdigest() == sha
    finally:
        p.close()


def _upload_all(settings, token: str, photos: list[bytes], answers: list[int] | None = None,
                also_refused: tuple[int, ...] = ()) -> tuple[dict[str, bytes], list[bytes]]:
    """Each photo uploaded once: (acknowledged by SHA-256, refused with 507 saying the lake is full,
    or with a status of ``also_refused``); each answer's status appended to ``answers``."""
    acknowledged: dict[str, bytes] = {}
    refused: list[bytes] = []
    with TestClient(create_app(settings)) as client:
        for body in photos:
            r = client.post("/api/images", headers=bearer(token), files={"file": ("p.jpg", body, "image/jpeg")})
            if answers is not None:
                answers.append(r.status_code)
            if r.status_code == 201:
                acknowledged[r.json()["id"]] = body
                continue
            if r.status_code == 507:
                assert r.json()["detail"].startswith("the data lake is full") and r.headers.get("retry-after")
            else:
                assert r.status_code in also_refused, r.text
            refused.append(body)
    return acknowledged, refused


def test_a_full_lake_refuses_uploads_with_507_and_keeps_nothing_half_written(small_lake_disk: Path,
                                                                             tmp_path: Path) -> None:
    settings = settings_for(tmp_path / "data")
    _, token = create_user_with_token(settings, "ines", Role.INSPECTOR)
    acknowledged, refused = _upload_all(settings, token, [_photo(n) for n in range(12)])
    assert acknowledged and refused, "the disk filled up part way"
    assert not list((small_lake_disk / "tmp").iterdir()), "no partial write left in the lake's tmp/"
    _state_is_clean(settings, acknowledged)

    subprocess.run(["mount", "-o", "remount,size=32m", str(small_lake_disk)], check=True)
    stored, still_refused = _upload_all(settings, token, refused)
    assert not still_refused and len(stored) == len(refused)
    acknowledged.update(stored)
    _state_is_clean(settings, acknowledged)


def test_a_full_minio_refuses_uploads_with_507_and_keeps_nothing_half_written(tmp_path: Path) -> None:
    """A real MinIO whose drive is a 12 MiB tmpfs: it answers XMinioStorageFull (507) once it sees
    the drive nearly full. A write that its free-space check let through (it caches a drive's free
    space for a moment) and that then ran out of room is answered IncompleteBody by MinIO itself (its
    short write), which the platform passes on as 503, retryable. Either way the refused uploads leave
    no object, staging key or triple; after the drive is grown they are stored."""
    from minio import Minio

    from campata.stores.lake.s3 import STAGING_PREFIX

    with _small_disk(tmp_path / "minio-drive", "12m") as drive, \
            minio_server(tmp_path / "minio", data_dir=drive / "data") as (endpoint, access, secret):
        bucket = f"full-{uuid.uuid4().hex[:12]}"
        settings = settings_for(tmp_path / "data", lake="s3", s3_endpoint=endpoint, s3_access_key=access,
                                s3_secret_key=secret, s3_secure=False, s3_bucket=bucket)
        _, token = create_user_with_token(settings, "ines", Role.INSPECTOR)
        photos = [_photo(n) for n in range(40)]
        answers: list[int] = []
        acknowledged, refused = _upload_all(settings, token, photos, answers, also_refused=(503,))
        assert acknowledged and refused, "the drive filled up part way"
        assert 507 in answers, answers
        client = Minio(endpoint, access_key=access, secret_key=secret, secure=False)
        assert not [o.object_name for o in client.list_objects(bucket, prefix=STAGING_PREFIX, recursive=True)]
        _state_is_clean(settings, acknowledged)

        subprocess.run(["mount", "-o", "remount,size=96m", str(drive)], check=True)
        deadline = time.monotonic() + 30  # MinIO caches a drive's free space for a moment
        while refused and time.monotonic() < deadline:
            stored, refused = _upload_all(settings, token, refused, also_refused=(503,))
            acknowledged.update(stored)
            time.sleep(0.5 if refused else 0)
        assert not refused, f"{len(refused)} uploads still refused after the drive was grown"
        assert len(acknowledged) == len(photos)
        _state_is_clean(settings, acknowledged)


def test_a_lake_write_that_fills_the_disk_between_its_bytes_and_its_metadata_leaves_nothing(tmp_path: Path) -> None:
    """The disk has room for an object's bytes (one page) but not for its metadata file: the write
    fails as LakeFullError and leaves neither a partial metadata file nor temporary bytes."""
    from campata.stores.lake.base import LakeFullError
    from campata.stores.lake.filesystem import FilesystemLake

    root = tmp_path / "lake"
    root.mkdir()
    r = subprocess.run(["mount", "-t", "tmpfs", "-o", "size=64k", "tmpfs", str(root)], capture_output=True, text=True)
    if r.returncode != 0:
        pytest.skip(f"cannot mount a small tmpfs for the lake here: {r.stderr.strip()}")
    try:
        lake = FilesystemLake(root)
        filler = root / "filler"
        with open(filler, "wb", buffering=0) as f:  # every page of the disk taken, then exactly one given back
            try:
                while True:
                    f.write(b"\0" * 4096)
            except OSError:
                pass
        os.truncate(filler, max(0, filler.stat().st_size - 4096) // 4096 * 4096)
        with pytest.raises(LakeFullError, match="is full"):
            lake.put_bytes("images/aa/one-page.jpg", b"x" * 4000, "image/jpeg")
        assert list((root / "tmp").iterdir()) == []
        assert lake.stat("images/aa/one-page.jpg") is None or lake.get_bytes("images/aa/one-page.jpg") == b"x" * 4000
    finally:
        subprocess.run(["umount", "-l", str(root)], check=False)
