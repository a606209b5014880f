"""infra/minio/init.py against a real MinIO server: the bucket and a user confined to it."""

from __future__ import annotations

import io
import os
import subprocess
import sys
from collections.abc import Iterator
from pathlib import Path

import pytest
from minio import Minio
from minio.error import S3Error

from tests.backend.servers import MinioEndpoint, minio_server

REPO = Path(__file__).resolve().parents[3]
INIT = REPO / "infra" / "minio" / "init.py"
APP_KEY, APP_SECRET = "campata-app", "app-secret-for-tests-0123456789"


@pytest.fixture(scope="module")
def fresh_minio(tmp_path_factory) -> Iterator[MinioEndpoint]:
    """A MinIO server of this module's own: the setup script's bucket and user stay out of other tests."""
    with minio_server(tmp_path_factory.mktemp("minio")) as endpoint:
        yield endpoint


def _run_init(minio: MinioEndpoint) -> subprocess.CompletedProcess:
    env = {
        "PATH": os.environ["PATH"],
        "MINIO_ENDPOINT": minio.endpoint,
        "MINIO_ROOT_USER": minio.access_key,
        "MINIO_ROOT_PASSWORD": minio.secret_key,
        "CAMPATA_S3_BUCKET": "campata",
        "CAMPATA_S3_ACCESS_KEY": APP_KEY,
        "CAMPATA_S3_SECRET_KEY": APP_SECRET,
    }
    return subprocess.run([sys.executable, str(INIT)], env=env, capture_output=True, text=True, timeout=120)


def test_init_creates_the_bucket_and_a_user_confined_to_it(fresh_minio: MinioEndpoint):
    first = _run_init(fresh_minio)
    assert first.returncode == 0, first.stderr
    assert "created bucket campata" in first.stdout

    app = Minio(fresh_minio.endpoint, access_key=APP_KEY, secret_key=APP_SECRET, secure=False)
    app.put_object("campata", "models/a.ifc", io.BytesIO(b"ISO-10303-21;"), 13)
    assert app.get_object("campata", "models/a.ifc").read() == b"ISO-10303-21;"
    assert [o.object_name for o in app.list_objects("campata", recursive=True)] == ["models/a.ifc"]
    app.remove_object("campata", "models/a.ifc")

    root = Minio(fresh_minio.endpoint, access_key=fresh_minio.access_key, secret_key=fresh_minio.secret_key,
                 secure=False)
    root.make_bucket("other")
    with pytest.raises(S3Error) as denied:
        app.put_object("other", "x", io.BytesIO(b"x"), 1)
    assert denied.value.code == "AccessDenied"
    with pytest.raises(S3Error) as denied:
        app.make_bucket("campata-2")
    assert denied.value.code == "AccessDenied"


def test_init_can_run_again(fresh_minio: MinioEndpoint):
    assert _run_init(fresh_minio).returncode == 0
    again = _run_init(fresh_minio)
    assert again.returncode == 0, again.stderr
    assert "bucket campata exists" in again.stdout


def test_init_says_which_setting_is_missing():
    completed = subprocess.run(
        [sys.executable, str(INIT)], env={"PATH": os.environ["PATH"]}, capture_output=True, text=True, timeout=60
    )
    assert completed.returncode == 1
    assert "MINIO_ENDPOINT is not set" in completed.stderr
