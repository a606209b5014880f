"""The log scraping of the backend suite (tests/backend/log_scraping.py) finds what it must: secrets
made by the platform's own code, in log records of any level and in a server's access log, in the
forms they travel in, and reports them masked."""

from __future__ import annotations

import base64
import logging
import threading
import secrets
import time
from pathlib import Path
from urllib.parse import quote

import httpx
import uvicorn
from fastapi import FastAPI

from campata.auth import passwords
from campata.auth.roles import Role
from campata.auth.testing import create_user_with_token
from campata.config import Settings
from campata.ntrip.client import Credentials

from tests.backend.log_scraping import REGISTRY, leaks_expected, scan_log_file
from tests.backend.servers import free_port


def test_a_token_made_by_the_platform_is_found_in_a_log_record_of_any_level(tmp_path: Path) -> None:
    settings = Settings(_env_file=None, data_dir=tmp_path / "data", secret_key="log-scraping-test-secret")
    _, token = create_user_with_token(settings, "lea", Role.VIEWER)
    quiet = logging.getLogger("campata.log-scraping-test")
    quiet.setLevel(logging.CRITICAL)
    with leaks_expected() as leaks:
        quiet.debug("presented %s", token)
        logging.getLogger("some.library").warning("clean line")
    assert [leak.kind for leak in leaks] == ["token secret"]
    assert token not in leaks[0].line and token.rsplit("_", 1)[1] not in leaks[0].line
    assert "presented" in leaks[0].line and "<token secret>" in leaks[0].line


def test_passwords_and_caster_credentials_are_found_in_tracebacks_and_encoded_forms() -> None:
    passwords.verify_password(passwords.hash_password("Correct Horse/7"), "Wrong-Horse-77")
    Credentials("rover", "caster-Pa55word")
    basic = base64.b64encode(b"rover:caster-Pa55word").decode()
    log = logging.getLogger("campata.log-scraping-test")
    with leaks_expected() as leaks:
        try:
            raise ValueError(f"caster refused Authorization: Basic {basic}")
        except ValueError:
            log.exception("relay failed")
        log.warning("sign-in with %s", "Wrong-Horse-77")
        log.warning("GET /sign-in?password=%s", quote("Correct Horse/7", safe=""))
    # "rover:" is 6 bytes: the Basic value holds the password's own base64 too
    assert [leak.kind for leak in leaks] == ["caster credentials, caster password", "password", "password"]
    assert all("Horse" not in leak.line and basic not in leak.line for leak in leaks)


def test_a_token_in_the_access_log_of_a_quiet_server_is_found() -> None:
    app = FastAPI()

    @app.get("/ws")
    def read_ws() -> dict[str, str]:
        return {}

    secret = secrets.token_urlsafe(32)  # made as the platform makes its secrets
    port = free_port()
    server = uvicorn.Server(uvicorn.Config(app, host="127.0.0.1", port=port, log_level="warning", lifespan="off"))
    thread = threading.Thread(target=server.run, daemon=True)
    with leaks_expected() as leaks:
        thread.start()
        deadline = time.monotonic() + 20
        while not server.started:
            assert time.monotonic() < deadline
            time.sleep(0.02)
        assert httpx.get(f"http://127.0.0.1:{port}/ws", params={"token": secret}).status_code == 200
        server.should_exit = True
        thread.join(20)
    assert [(leak.kind, leak.source) for leak in leaks] == [("token secret", "logger 'uvicorn.access' INFO")]


def test_a_secret_in_a_server_log_file_is_found(tmp_path: Path) -> None:
    secret = secrets.token_urlsafe(32)
    assert REGISTRY.found_in(f"x{secret}x")
    log = tmp_path / "campata-serve.log"
    log.write_text(f'INFO:     127.0.0.1:5 - "GET /api/ntrip/ws?token={secret} HTTP/1.1" 101\nINFO: clean\n')
    with leaks_expected() as leaks:
        scan_log_file(log, "server log")
    assert len(leaks) == 1 and secret not in leaks[0].line and "campata-serve.log" in leaks[0].source
