"""infra/minio/init.py against a real MinIO server: the bucket and a user confined to it."""

from __future__ import annotations

import io
import os
import socket
import subprocess
import sys
import time
from collections.abc import Iterator
from pathlib import Path

import pytest
from minio import Minio
from minio.error import S3Error

REPO = Path(__file__).resolve().parents[3]
INIT = REPO / "infra" / "minio" / "init.py"
ROOT_USER, ROOT_PASSWORD = "root-for-tests", "root-password-for-tests-0123456789"
APP_KEY, APP_SECRET = "campata-app", "app-secret-for-tests-0123456789"


def _free_port() -> int:
    with socket.socket() as probe:
        probe.bind(("127.0.0.1", 0))
        return probe.getsockname()[1]


@pytest.fixture(scope="module")
def minio_endpoint(tmp_path_factory) -> Iterator[str]:
    binary = os.environ.get("CAMPATA_MINIO_BIN", str(Path.home() / ".cache/campata/minio-bin/minio"))
    if not Path(binary).is_file():
        pytest.fail(f"MinIO server not found at {binary}: run `make install-minio`")
    port = _free_port()
    endpoint = f"127.0.0.1:{port}"
    process = subprocess.Popen(
        [binary, "server", str(tmp_path_factory.mktemp("minio")), "--address", endpoint, "--console-address", f"127.0.0.1:{_free_port()}", "--quiet"],
        env={**os.environ, "MINIO_ROOT_USER": ROOT_USER, "MINIO_ROOT_PASSWORD": ROOT_PASSWORD},
        stdout=subprocess.DEVNULL,
        stderr=subprocess.PIPE,
    )
    try:
        deadline = time.monotonic() + 30
        while True:
            try:
                with socket.create_connection(("127.0.0.1", port), timeout=1):
                    break
            except OSError:
                if process.poll() is not None or time.monotonic() > deadline:
                    raise RuntimeError(f"MinIO did not start: {process.stderr.read().decode()}") from None
                time.sleep(0.1)
        yield endpoint
    finally:
        process.terminate()
        process.wait(timeout=30)


def _run_init(endpoint: str) -> subprocess.CompletedProcess:
    env = {
        "PATH": os.environ["PATH"],
        "MINIO_ENDPOINT": endpoint,
        "MINIO_ROOT_USER": ROOT_USER,
        "MINIO_ROOT_PASSWORD": ROOT_PASSWORD,
        "CAMPATA_S3_BUCKET": "campata",
        "CAMPATA_S3_ACCESS_KEY": APP_KEY,
        "CAMPATA_S3_SECRET_KEY": APP_SECRET,
    }
    return subprocess.run([sys.executable, str(INIT)], env=env, capture_output=True, text=True, timeout=120)


def test_init_creates_the_bucket_and_a_user_confined_to_it(minio_endpoint: str):
    first = _run_init(minio_endpoint)
    assert first.returncode == 0, first.stderr
    assert "created bucket campata" in first.stdout

    app = Minio(minio_endpoint, access_key=APP_KEY, secret_key=APP_SECRET, secure=False)
    app.put_object("campata", "models/a.ifc", io.BytesIO(b"ISO-10303-21;"), 13)
    assert app.get_object("campata", "models/a.ifc").read() == b"ISO-10303-21;"
    assert [o.object_name for o in app.list_objects("campata", recursive=True)] == ["models/a.ifc"]
    app.remove_object("campata", "models/a.ifc")

    root = Minio(minio_endpoint, access_key=ROOT_USER, secret_key=ROOT_PASSWORD, secure=False)
    root.make_bucket("other")
    with pytest.raises(S3Error) as denied:
        app.put_object("other", "x", io.BytesIO(b"x"), 1)
    assert denied.value.code == "AccessDenied"
    with pytest.raises(S3Error) as denied:
        app.make_bucket("campata-2")
    assert denied.value.code == "AccessDenied"


def test_init_can_run_again(minio_endpoint: str):
    assert _run_init(minio_endpoint).returncode == 0
    again = _run_init(minio_endpoint)
    assert again.returncode == 0, again.stderr
    assert "bucket campata exists" in again.stdout


def test_init_says_which_setting_is_missing():
    completed = subprocess.run(
        [sys.executable, str(INIT)], env={"PATH": os.environ["PATH"]}, capture_output=True, text=True, timeout=60
    )
    assert completed.returncode == 1
    assert "MINIO_ENDPOINT is not set" in completed.stderr
