"""The NTRIP relay routes end to end: page WebSocket -> platform -> local caster -> back."""

from __future__ import annotations

import base64
import json
import logging
from collections.abc import Iterator
from pathlib import Path

import pytest
from fastapi import FastAPI
from fastapi.testclient import TestClient
from starlette.websockets import WebSocketDisconnect

from campata.api.routes import ntrip
from campata.auth.testing import bearer, create_user_with_token
from campata.config import Settings


@pytest.fixture
def settings(tmp_path: Path, caster) -> Settings:
    # The local caster is on loopback: the relay reaches it only because it is listed.
    return Settings(data_dir=tmp_path / "data", secret_key="a-test-pepper-that-is-not-the-default",
                    ntrip_casters=f"{caster.address},127.0.0.1:1")


@pytest.fixture
def tokens(settings: Settings) -> dict[str, str]:
    return {
        role: create_user_with_token(settings, f"{role}-user", role)[1] for role in ("viewer", "inspector")
    }


@pytest.fixture
def client(settings: Settings) -> Iterator[TestClient]:
    app = FastAPI()
    app.state.settings = settings
    app.include_router(ntrip.router)
    with TestClient(app) as test_client:
        yield test_client
    if hasattr(app.state, "auth_store"):
        app.state.auth_store.close()


def request_for(caster, *, version=2, mountpoint=None, password=None) -> str:
    return json.dumps({
        "caster": caster.address, "mountpoint": mountpoint or caster.mountpoint, "username": caster.username,
        "password": caster.password if password is None else password, "version": version,
    })


def protocols(token: str) -> list[str]:
    return [ntrip.SUBPROTOCOL, f"{ntrip.TOKEN_SUBPROTOCOL_PREFIX}{token}"]


@pytest.mark.parametrize("version", [1, 2])
def test_the_page_receives_exactly_the_casters_rtcm_frames(client, tokens, caster, version):
    with client.websocket_connect("/api/ntrip/stream", subprotocols=protocols(tokens["inspector"])) as ws:
        assert ws.accepted_subprotocol == ntrip.SUBPROTOCOL
        ws.send_text(request_for(caster, version=version))
        status = json.loads(ws.receive_text())
        assert status == {"type": "status", "state": "streaming", "caster": caster.address,
                          "mountpoint": caster.mountpoint, "version": version}
        received = [ws.receive_bytes() for _ in caster.frames]
    assert received == caster.frames
    assert b"".join(received) == caster.stream_bytes


def test_the_token_may_come_as_a_query_parameter(client, tokens, caster):
    with client.websocket_connect(f"/api/ntrip/stream?token={tokens['inspector']}") as ws:
        ws.send_text(request_for(caster))
        assert json.loads(ws.receive_text())["state"] == "streaming"
        assert ws.receive_bytes() == caster.frames[0]


def test_gga_from_the_page_reaches_the_caster(client, tokens, caster):
    gga = "$GNGGA,101010.00,4051.10800,N,01416.08600,E,4,24,0.5,22.000,M,48.100,M,1.0,0000*63"
    with client.websocket_connect("/api/ntrip/stream", subprotocols=protocols(tokens["inspector"])) as ws:
        ws.send_text(request_for(caster, version=1))
        ws.receive_text()
        ws.send_text(json.dumps({"type": "gga", "sentence": gga}))
        for _ in caster.frames:
            ws.receive_bytes()
    assert gga in caster.gga_lines


@pytest.mark.parametrize("version", [1, 2])
def test_a_refused_caster_password_is_reported_and_never_logged(client, tokens, caster, caplog, version):
    caplog.set_level(logging.DEBUG)
    wrong = "not-the-Pa55word"
    with client.websocket_connect("/api/ntrip/stream", subprotocols=protocols(tokens["inspector"])) as ws:
        ws.send_text(request_for(caster, version=version, password=wrong))
        error = json.loads(ws.receive_text())
        with pytest.raises(WebSocketDisconnect) as closed:
            ws.receive_text()
    assert error["type"] == "error" and error["code"] == "caster-unauthorized"
    assert closed.value.code == ntrip.CLOSE_CASTER_ERROR
    everything = caplog.text + json.dumps(error)
    for secret in (wrong, base64.b64encode(f"{caster.username}:{wrong}".encode()).decode(), caster.username):
        assert secret not in everything


def test_a_caster_drop_mid_stream_is_reported_after_the_complete_frames(client, tokens, caster):
    with client.websocket_connect("/api/ntrip/stream", subprotocols=protocols(tokens["inspector"])) as ws:
        ws.send_text(request_for(caster, mountpoint=caster.drop_mountpoint))
        ws.receive_text()
        received = []
        while True:
            message = ws.receive()
            if message.get("bytes") is not None:
                received.append(message["bytes"])
            else:
                error = json.loads(message["text"])
                break
    assert received == caster.frames[: caster.drop_after_frames]
    assert error["code"] == "caster-disconnected"


def test_an_unknown_mountpoint_is_reported(client, tokens, caster):
    with client.websocket_connect("/api/ntrip/stream", subprotocols=protocols(tokens["inspector"])) as ws:
        ws.send_text(request_for(caster, mountpoint="NOPE"))
        assert json.loads(ws.receive_text())["code"] == "mountpoint-unknown"


@pytest.mark.parametrize(("token_role", "code", "close_code"), [
    (None, "unauthorized", ntrip.CLOSE_UNAUTHORIZED),
    ("garbage", "unauthorized", ntrip.CLOSE_UNAUTHORIZED),
    ("viewer", "forbidden", ntrip.CLOSE_FORBIDDEN),
])
def test_the_stream_needs_an_inspector_token(client, tokens, token_role, code, close_code):
    offered = [ntrip.SUBPROTOCOL]
    if token_role == "garbage":
        offered.append("bearer.cmp_not_a_token")
    elif token_role:
        offered.append(f"bearer.{tokens[token_role]}")
    with client.websocket_connect("/api/ntrip/stream", subprotocols=offered) as ws:
        assert json.loads(ws.receive_text())["code"] == code
        with pytest.raises(WebSocketDisconnect) as closed:
            ws.receive_text()
    assert closed.value.code == close_code


def test_a_malformed_first_message_is_refused_without_echoing_it(client, tokens):
    with client.websocket_connect("/api/ntrip/stream", subprotocols=protocols(tokens["inspector"])) as ws:
        ws.send_text(json.dumps({"caster": "127.0.0.1:2101", "password": "p4ss-in-a-bad-request"}))
        error = json.loads(ws.receive_text())
    assert error["code"] == "bad-request" and "mountpoint" in error["message"]
    assert "p4ss" not in error["message"]


def test_sourcetable_route_lists_the_casters_mountpoints(client, tokens, caster):
    answer = client.get("/api/ntrip/sourcetable", params={"caster": caster.address, "version": 1},
                        headers=bearer(tokens["viewer"]))
    assert answer.status_code == 200
    body = answer.json()
    assert body["complete"] is True
    assert [s["mountpoint"] for s in body["streams"]] == [caster.mountpoint, caster.drop_mountpoint]


def test_sourcetable_route_needs_a_token_and_reports_an_unreachable_caster(client, tokens):
    assert client.get("/api/ntrip/sourcetable", params={"caster": "127.0.0.1:1"}).status_code == 401
    answer = client.get("/api/ntrip/sourcetable", params={"caster": "127.0.0.1:1"}, headers=bearer(tokens["viewer"]))
    assert answer.status_code == 502
    assert "127.0.0.1:1" in answer.json()["detail"]
    bad = client.get("/api/ntrip/sourcetable", params={"caster": "bad host!"}, headers=bearer(tokens["viewer"]))
    assert bad.status_code == 422


def test_an_unlisted_caster_on_a_private_address_is_refused(client, tokens, caster):
    for address in ("127.0.0.1:2101", "10.1.2.3:2101", "[::1]:2101", "localhost:2101"):
        with client.websocket_connect("/api/ntrip/stream", subprotocols=protocols(tokens["inspector"])) as ws:
            ws.send_text(json.dumps({"caster": address, "mountpoint": caster.mountpoint}))
            error = json.loads(ws.receive_text())
        assert error["code"] == "caster-not-allowed", address
    answer = client.get("/api/ntrip/sourcetable", params={"caster": "192.168.1.10:2101"},
                        headers=bearer(tokens["viewer"]))
    assert answer.status_code == 403
    assert "CAMPATA_NTRIP_CASTERS" in answer.json()["detail"]


def test_the_platform_app_mounts_the_relay_under_the_ntrip_service(tmp_path, caster):
    from campata.main import create_app

    settings = Settings(data_dir=tmp_path / "platform", secret_key="a-test-pepper-that-is-not-the-default",
                        services="ntrip", ntrip_casters=caster.address)
    token = create_user_with_token(settings, "field-inspector", "inspector")[1]
    with TestClient(create_app(settings)) as app_client:
        assert app_client.get("/api/ntrip/sourcetable", params={"caster": caster.address}).status_code == 401
        with app_client.websocket_connect("/api/ntrip/stream", subprotocols=protocols(token)) as ws:
            ws.send_text(request_for(caster))
            assert json.loads(ws.receive_text())["state"] == "streaming"
            assert ws.receive_bytes() == caster.frames[0]
