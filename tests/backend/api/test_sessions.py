"""Recorded field sessions through the API on the demo viaduct: upload (idempotent by content
hash), metadata in the graph with its scene, listing, a byte-for-byte download; bad logs and
viewers refused with nothing stored."""

from __future__ import annotations

import json

import pytest
from fastapi.testclient import TestClient

from campata import vocab
from campata.auth.roles import Role
from campata.auth.testing import bearer, create_user_with_token
from campata.config import Settings
from campata.main import create_app
from campata.services.sessions import SESSIONS_GRAPH, session_iri

from tests.backend.images.conftest import demo_data, demo_template  # noqa: F401 - fixtures


@pytest.fixture
def env(demo_data):  # noqa: F811 - the fixture imported above
    data_dir, info = demo_data
    settings = Settings(data_dir=data_dir, secret_key="a-sessions-test-pepper")
    _, inspector = create_user_with_token(settings, "ines", Role.INSPECTOR)
    _, viewer = create_user_with_token(settings, "vito", Role.VIEWER)
    app = create_app(settings)
    with TestClient(app) as client:
        yield client, app, info, bearer(inspector), bearer(viewer)


def session_log(info, n_frames=120) -> bytes:
    """A device session at the demo viaduct: meta, receiver bytes, a fix, 60 Hz viewer poses, a capture."""
    g = info["georeference"]
    meta = {"type": "meta", "format": "campata-session", "version": 1, "source": "device", "created": "2026-12-19T10:00:00.000Z",
            "device": {"userAgent": "test"}, "receiver": {"transport": "nus", "name": "Replayed receiver"}}
    lines = [meta, {"type": "ble", "t": 1.0, "service": "6e400001-b5a3-f393-e0a9-e50e24dcca9e",
                    "characteristic": "6e400003-b5a3-f393-e0a9-e50e24dcca9e", "data": "JEdOR0dB"},
             {"type": "fix", "t": 1.0, "lat": g["latitude_deg"], "lon": g["longitude_deg"], "alt": 20.0, "hacc": 0.014, "fix": "fixed"}]
    for i in range(n_frames):
        lines.append({"type": "xr", "t": 1.0 + i / 60, "position": {"x": 0, "y": 1.6, "z": -i / 60}, "orientation": {"x": 0, "y": 0, "z": 0, "w": 1}})
    lines.append({"type": "capture", "t": 1.0 + n_frames / 60, "id": "photo-1"})
    return "".join(json.dumps(x) + "\n" for x in lines).encode()


def post(client, headers, data):
    return client.post("/api/sessions", content=data, headers={**headers, "Content-Type": "application/jsonl"})


def test_a_session_is_stored_once_with_its_metadata_scene_and_author_and_downloads_byte_for_byte(env):
    client, app, info, inspector, viewer = env
    data = session_log(info)
    answer = post(client, inspector, data)
    assert answer.status_code == 201, answer.text
    s = answer.json()
    assert s["created_now"] is True and s["author"] == "ines" and s["scene_id"] == info["scene_id"]
    assert s["records"] == {"ble": 1, "fix": 1, "xr": 120, "capture": 1}
    assert s["duration_s"] == pytest.approx(2.0, abs=1e-9)
    assert s["receiver"] == {"transport": "nus", "name": "Replayed receiver"} and s["device"] == {"userAgent": "test"}
    again = post(client, inspector, data)
    assert again.status_code == 200 and again.json()["id"] == s["id"] and again.json()["created_now"] is False
    listed = client.get("/api/sessions", headers=viewer).json()
    assert listed["count"] == 1 and listed["data"][0]["id"] == s["id"]
    assert client.get("/api/sessions", params={"scene_id": "no-such-scene"}, headers=viewer).json()["count"] == 0
    assert client.get(f"/api/sessions/{s['id']}/file", headers=viewer).content == data
    rows = app.state.platform.graph.select(
        f"SELECT ?who ?scene WHERE {{ GRAPH <{SESSIONS_GRAPH}> {{ <{session_iri(s['id'])}> <{vocab.PROV}wasAttributedTo> ?who ;"
        f" <{vocab.CAMPATA}inScene> ?scene }} }}")
    assert rows == [{"who": vocab.user_iri("ines"), "scene": vocab.scene_iri(info["scene_id"])}]


def test_what_is_not_a_session_log_is_refused_with_its_line_and_nothing_is_stored(env):
    client, app, info, inspector, viewer = env
    good = session_log(info, n_frames=3).decode().splitlines(keepends=True)
    no_meta = "".join(good[1:]).encode()
    back_in_time = "".join(good[:3] + [good[4], good[3]] + good[5:]).encode()
    broken = "".join(good[:2] + ["{not json\n"] + good[2:]).encode()
    huge = json.loads(good[0])
    huge["device"] = {"userAgent": "x" * (17 << 20)}  # past the graph store's 16 MiB per statement
    huge_meta = "".join([json.dumps(huge) + "\n"] + good[1:]).encode()
    for data, where in ((no_meta, "line 1"), (back_in_time, "line 5"), (broken, "line 3"), (huge_meta, "line 1: the meta record's device")):
        answer = post(client, inspector, data)
        assert answer.status_code == 422 and answer.json()["detail"].startswith(where), answer.text
    assert post(client, viewer, session_log(info)).status_code == 403
    assert client.get("/api/sessions", headers=viewer).json()["count"] == 0
    assert client.get("/api/sessions/" + "0" * 64, headers=viewer).status_code == 404
    assert list(app.state.platform.lake.list("sessions/")) == []
