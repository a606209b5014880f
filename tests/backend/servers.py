"""Real store servers for the tests: ``oxigraph serve`` and MinIO, each on a free loopback port.

Both are context managers that start the server, wait until it answers, yield its addresses and
always stop it on exit. A missing binary is an error naming the make target that installs it: CI
installs both, so a test never silently skips them.
"""

from __future__ import annotations

import contextlib
import os
import secrets
import shutil
import socket
import subprocess
import sys
import time
from collections.abc import Callable, Iterator
from pathlib import Path
from typing import NamedTuple

import httpx

from tests.backend.log_scraping import scan_log_file

READY_TIMEOUT_S = 30.0
STOP_TIMEOUT_S = 10.0
ORACLE_QUERY_TIMEOUT_S = 20
"""``oxigraph serve --timeout-s``: the server's own cut-off for a runaway query."""


class ServerBinaryMissing(RuntimeError):
    """The server binary is not installed."""


class ServerStartError(RuntimeError):
    """The server exited or never became ready."""


class OxigraphEndpoint(NamedTuple):
    query_url: str
    update_url: str
    store_url: str


class MinioEndpoint(NamedTuple):
    endpoint: str
    """host:port, no scheme (what the ``minio`` client wants)."""
    access_key: str
    secret_key: str


def free_port() -> int:
    """A TCP port on 127.0.0.1 that nothing listens on right now."""
    with socket.socket(socket.AF_INET, socket.SOCK_STREAM) as sock:
        sock.bind(("127.0.0.1", 0))
        return sock.getsockname()[1]


def oxigraph_binary() -> Path:
    candidates = [os.environ.get("CAMPATA_OXIGRAPH_BIN"), str(Path(sys.executable).with_name("oxigraph")), shutil.which("oxigraph")]
    for candidate in candidates:
        if candidate and Path(candidate).is_file() and os.access(candidate, os.X_OK):
            return Path(candidate)
    raise ServerBinaryMissing(
        "the oxigraph server binary was not found (looked at $CAMPATA_OXIGRAPH_BIN, beside the Python "
        "interpreter and on PATH); install it with `make install-python` (PyPI package `oxigraph`)"
    )


def minio_binary() -> Path:
    path = Path(os.environ.get("CAMPATA_MINIO_BIN", Path.home() / ".cache/campata/minio-bin/minio"))
    if not (path.is_file() and os.access(path, os.X_OK)):
        raise ServerBinaryMissing(f"the MinIO server binary is missing at {path}; build it with `make install-minio`")
    return path


@contextlib.contextmanager
def oxigraph_server(tmp_dir: Path) -> Iterator[OxigraphEndpoint]:
    """``oxigraph serve`` on disk under ``tmp_dir``, union default graph, on a free port."""
    binary = oxigraph_binary()
    tmp_dir = Path(tmp_dir)

    def command(port: int) -> list[str]:
        return [
            str(binary), "serve",
            "--location", str(tmp_dir / "oxigraph-data"),
            "--bind", f"127.0.0.1:{port}",
            "--union-default-graph",
            "--timeout-s", str(ORACLE_QUERY_TIMEOUT_S),
        ]

    with _serving(command, "/query?query=ASK%7B%7D", tmp_dir / "oxigraph.log", env=None) as (port, _):
        base = f"http://127.0.0.1:{port}"
        yield OxigraphEndpoint(f"{base}/query", f"{base}/update", f"{base}/store")


@contextlib.contextmanager
def minio_server(tmp_dir: Path, data_dir: Path | None = None) -> Iterator[MinioEndpoint]:
    """A MinIO server storing under ``tmp_dir`` (its objects in ``data_dir`` when given, e.g. a
    small disk of their own) with fresh random root credentials, on free ports."""
    binary = minio_binary()
    tmp_dir = Path(tmp_dir)
    objects_dir = Path(data_dir) if data_dir is not None else tmp_dir / "minio-data"
    access_key = "campata-" + secrets.token_hex(6)
    secret_key = secrets.token_urlsafe(24)
    env = {
        **os.environ,
        "MINIO_ROOT_USER": access_key,
        "MINIO_ROOT_PASSWORD": secret_key,
        "MINIO_BROWSER": "off",
        "HOME": str(tmp_dir),  # MinIO keeps its client config under $HOME/.minio
    }

    def command(port: int) -> list[str]:
        return [
            str(binary), "server", str(objects_dir),
            "--address", f"127.0.0.1:{port}",
            "--console-address", f"127.0.0.1:{free_port()}",
            "--quiet",
        ]

    with _serving(command, "/minio/health/ready", tmp_dir / "minio.log", env=env) as (port, _):
        yield MinioEndpoint(f"127.0.0.1:{port}", access_key, secret_key)


class CampataServer(NamedTuple):
    url: str
    pid: int


@contextlib.contextmanager
def campata_server(tmp_dir: Path, env: dict[str, str]) -> Iterator[CampataServer]:
    """``campata serve`` (this checkout's platform, as deployed: uvicorn on loopback) with the
    ``CAMPATA_*`` settings of ``env`` added to this process's environment, on a free port."""

    def command(port: int) -> list[str]:
        return [sys.executable, "-c", "from campata.cli import app; app()", "serve", "--port", str(port)]

    with _serving(command, "/api/health", Path(tmp_dir) / "campata-serve.log", env={**os.environ, **env}) as (port, p):
        yield CampataServer(f"http://127.0.0.1:{port}", p.pid)


START_ATTEMPTS = 3
"""A free port can be taken by another process between choosing it and the server binding it."""


@contextlib.contextmanager
def _serving(
    command: Callable[[int], list[str]], ready_path: str, log_path: Path, env: dict[str, str] | None,
    ready_timeout_s: float = READY_TIMEOUT_S,
) -> Iterator[tuple[int, subprocess.Popen]]:
    """Start ``command(port)`` until it is ready on a free port; yield the port and the process;
    always stop it."""
    log_path.parent.mkdir(parents=True, exist_ok=True)
    for attempt in range(1, START_ATTEMPTS + 1):
        port = free_port()
        with open(log_path, "wb") as log:
            process = subprocess.Popen(
                command(port), stdout=log, stderr=subprocess.STDOUT, stdin=subprocess.DEVNULL, env=env
            )
            try:
                try:
                    _wait_ready(process, f"http://127.0.0.1:{port}{ready_path}", log_path, ready_timeout_s)
                except ServerStartError:
                    if attempt < START_ATTEMPTS and process.poll() is not None:
                        continue  # exited at start, most likely on a port taken meanwhile: try another
                    raise
                yield port, process
                return
            finally:
                _stop(process)
                scan_log_file(log_path, "server log")


def _stop(process: subprocess.Popen) -> None:
    if process.poll() is not None:
        return
    process.terminate()
    try:
        process.wait(timeout=STOP_TIMEOUT_S)
    except subprocess.TimeoutExpired:
        process.kill()
        process.wait()


def _wait_ready(process: subprocess.Popen, url: str, log_path: Path, timeout_s: float) -> None:
    deadline = time.monotonic() + timeout_s
    while time.monotonic() < deadline:
        if process.poll() is not None:
            raise ServerStartError(f"{process.args[0]} exited with code {process.returncode}: {_tail(log_path)}")
        try:
            if httpx.get(url, timeout=1.0).status_code == 200:
                return
        except httpx.TransportError:
            pass
        time.sleep(0.05)
    raise ServerStartError(f"{process.args[0]} was not ready at {url} after {timeout_s:g} s: {_tail(log_path)}")


def _tail(log_path: Path, size: int = 2000) -> str:
    try:
        return log_path.read_bytes()[-size:].decode("utf-8", "replace")
    except OSError:
        return "(no log)"
