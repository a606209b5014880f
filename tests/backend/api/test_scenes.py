"""Scenes through HTTP, access control on every platform route, OpenAPI and health."""

from __future__ import annotations

from pathlib import Path

import pytest

from campata import vocab
from tests.backend.api.conftest import Api


def test_a_manager_creates_a_scene_that_viewers_list_and_read(any_api: Api) -> None:
    api = any_api
    r = api.client.post("/api/scenes", json={"name": "  Volto Santo ", "description": "Naples ring road"},
                        headers=api.as_("manager"))
    assert r.status_code == 201
    scene = r.json()
    assert scene["name"] == "Volto Santo" and scene["model_count"] == 0
    assert scene["organisation"] == "default" and scene["your_role"] == "manager"
    as_viewer = {**scene, "your_role": "viewer"}  # the same scene, with the viewer's role in its organisation
    listed = api.client.get("/api/scenes", headers=api.as_("viewer")).json()
    assert listed["count"] == 1 and listed["data"][0] == as_viewer
    assert api.client.get(f"/api/scenes/{scene['id']}", headers=api.as_("viewer")).json() == as_viewer
    # the scene graph is the source of truth: SPARQL sees the scene
    assert api.platform.graph.ask(
        f"ASK {{ GRAPH <{vocab.scene_iri(scene['id'])}> {{ ?s a <{vocab.CAMPATA}Scene> ; "
        f"<{vocab.RDFS}label> \"Volto Santo\" }} }}"
    )


def test_scene_names_are_unique_regardless_of_case(api: Api) -> None:
    assert api.client.post("/api/scenes", json={"name": "Volto Santo"}, headers=api.as_("manager")).status_code == 201
    r = api.client.post("/api/scenes", json={"name": "VOLTO SANTO"}, headers=api.as_("manager"))
    assert r.status_code == 409 and "exists already" in r.json()["detail"]
    r = api.client.post("/api/scenes", json={"name": "   "}, headers=api.as_("manager"))
    assert r.status_code == 422


def test_deleting_a_scene_deletes_its_models(api: Api, viaduct_ifc: Path) -> None:
    scene = api.client.post("/api/scenes", json={"name": "s"}, headers=api.as_("manager")).json()
    with open(viaduct_ifc, "rb") as f:
        up = api.client.post(f"/api/scenes/{scene['id']}/models", files={"file": (viaduct_ifc.name, f)},
                             headers=api.as_("inspector")).json()
    api.platform.jobs.wait(up["job_id"])
    assert api.client.delete(f"/api/scenes/{scene['id']}", headers=api.as_("inspector")).status_code == 403
    assert api.client.delete(f"/api/scenes/{scene['id']}", headers=api.as_("manager")).status_code == 204
    assert api.client.get(f"/api/scenes/{scene['id']}", headers=api.as_("viewer")).status_code == 404
    assert api.client.get(f"/api/models/{up['id']}", headers=api.as_("viewer")).status_code == 404
    assert api.platform.graph.named_graphs() == []
    assert list(api.platform.lake.list("")) == []


ROUTES = [
    ("GET", "/api/scenes", "viewer"),
    ("POST", "/api/scenes", "manager"),
    ("GET", "/api/scenes/x", "viewer"),
    ("DELETE", "/api/scenes/x", "manager"),
    ("GET", "/api/scenes/x/models", "viewer"),
    ("POST", "/api/scenes/x/models", "inspector"),
    ("GET", "/api/models/nearby?lat=40&lon=14", "viewer"),
    ("GET", "/api/models/x", "viewer"),
    ("GET", "/api/models/x/ifc", "viewer"),
    ("PATCH", "/api/models/x", "inspector"),
    ("DELETE", "/api/models/x", "inspector"),
    ("GET", "/api/jobs/x", "viewer"),
    ("GET", "/api/jobs/x/events", "viewer"),
]
LADDER = ["viewer", "inspector", "manager", "admin"]


@pytest.mark.parametrize("method, path, needed", ROUTES)
def test_every_route_needs_a_valid_token_with_the_right_role(api: Api, method: str, path: str, needed: str) -> None:
    body = {"json": {"name": "n"}} if method in ("POST", "PATCH") and "models" not in path else {}
    r = api.client.request(method, path, **body)
    assert r.status_code == 401 and "API token" in r.json()["detail"]
    r = api.client.request(method, path, headers={"Authorization": "Bearer cmp_not-a-real-token"}, **body)
    assert r.status_code == 401
    r = api.client.request(method, path, headers={"Authorization": "Basic dXNlcjpwdw=="}, **body)
    assert r.status_code == 401
    for role in LADDER[: LADDER.index(needed)]:
        r = api.client.request(method, path, headers=api.as_(role), **body)
        assert r.status_code == 403, role
        assert f"needs the {needed} role" in r.json()["detail"]
    r = api.client.request(method, path, headers=api.as_(needed), **body)
    assert r.status_code not in (401, 403)


def test_openapi_describes_the_platform_routes_and_schemas(api: Api) -> None:
    doc = api.client.get("/api/openapi.json").json()
    for path in ("/api/scenes", "/api/scenes/{scene_id}", "/api/scenes/{scene_id}/models", "/api/models/nearby",
                 "/api/models/{model_id}", "/api/models/{model_id}/ifc", "/api/jobs/{job_id}",
                 "/api/jobs/{job_id}/events", "/api/health"):
        assert path in doc["paths"], path
    schemas = doc["components"]["schemas"]
    for name in ("SceneCreate", "ScenePublic", "ScenesPublic", "ModelPublic", "ModelsPublic", "ModelUpdate",
                 "JobPublic", "NearbyModelsPublic"):
        assert name in schemas, name
    upload = doc["paths"]["/api/scenes/{scene_id}/models"]["post"]["requestBody"]["content"]["multipart/form-data"]
    assert set(upload["schema"]["properties"]) >= {"file", "lat", "lon", "alt", "azimuth"}
    photo = doc["paths"]["/api/images"]["post"]["requestBody"]
    form = photo["content"]["multipart/form-data"]["schema"]
    assert photo["required"] is True and form["required"] == ["file"]
    assert form["properties"]["file"] == {"type": "string", "format": "binary", "description": "The JPEG photo."}
    assert set(form["properties"]) == {"file", "scene_id"}


def test_the_api_description_is_served_at_api_docs(api: Api) -> None:
    assert "swagger" in api.client.get("/api/docs").text.lower()


def test_health_reports_every_store(any_api: Api) -> None:
    r = any_api.client.get("/api/health")
    assert r.status_code == 200
    body = r.json()
    assert body["status"] == "ok"
    assert body["graph"]["ok"] and body["lake"]["ok"] and body["index"]["ok"]


def test_health_and_requests_answer_503_when_the_graph_store_is_down(api: Api, monkeypatch) -> None:
    from campata.stores.graph.base import GraphStoreError

    def down(*args, **kwargs):
        raise GraphStoreError("connection refused to http://10.0.0.1:7878")

    monkeypatch.setattr(api.platform.graph, "ask", down)
    monkeypatch.setattr(api.platform.graph, "update", down)
    r = api.client.get("/api/health")
    assert r.status_code == 503 and r.json()["graph"]["ok"] is False
    assert "10.0.0.1" not in r.text
    r = api.client.post("/api/scenes", json={"name": "s"}, headers=api.as_("manager"))
    assert r.status_code == 503 and r.headers["retry-after"]
    assert r.json()["detail"] == "the graph store is unavailable; try again shortly"
    # nothing half-written: the scene's index row went with the failed graph write
    monkeypatch.undo()
    assert api.client.get("/api/scenes", headers=api.as_("viewer")).json()["count"] == 0
