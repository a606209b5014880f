"""Field corrections of a model's georeference (height, yaw) through the API on the demo viaduct:
a new revision with its provenance in the graph, applied to every reader, refused for a viewer,
refused when made against a stale revision, reverted by a manager (and only by a manager)."""

from __future__ import annotations

import time

import pytest
from fastapi.testclient import TestClient

from campata import vocab
from campata.auth.roles import Role
from campata.auth.testing import bearer, create_user_with_token
from campata.config import Settings
from campata.main import create_app
from campata.services.georef_revisions import revisions_graph_iri

from tests.backend.images.conftest import demo_data, demo_template  # noqa: F401 - fixtures


@pytest.fixture
def env(demo_data):  # noqa: F811 - the fixture imported above
    data_dir, info = demo_data
    settings = Settings(data_dir=data_dir, secret_key="a-georeference-test-pepper")
    _, inspector = create_user_with_token(settings, "ines", Role.INSPECTOR)
    _, viewer = create_user_with_token(settings, "vito", Role.VIEWER)
    _, manager = create_user_with_token(settings, "mara", Role.MANAGER)
    app = create_app(settings)
    with TestClient(app) as client:
        yield client, app, info, bearer(inspector), bearer(viewer), bearer(manager)


def wait_for(client, job, headers) -> None:
    deadline = time.monotonic() + 60
    while job["status"] not in ("done", "failed"):
        assert time.monotonic() < deadline, "the georeference job did not finish"
        time.sleep(0.1)
        job = client.get(f"/api/jobs/{job['id']}", headers=headers).json()
    assert job["status"] == "done", job["message"]


REGISTRATION = {"mode": "rtk", "sigma_pos_m": 0.021, "sigma_alt_m": 0.034, "sigma_heading_deg": 0.12,
                "latitude_deg": 40.86921, "longitude_deg": 14.25739}


def test_a_height_correction_is_a_new_revision_seen_by_everyone_with_its_author_and_registration(env):
    client, app, info, inspector, viewer, manager = env
    model_id = info["model_id"]
    before = client.get(f"/api/models/{model_id}", headers=viewer).json()["georeference"]
    answer = client.post(f"/api/models/{model_id}/georeference/corrections", headers=inspector,
                         json={"height_offset_m": 0.35, "yaw_offset_deg": 0.2, "registration": REGISTRATION, "expected_revision": 0})
    assert answer.status_code == 201, answer.text
    created = answer.json()
    assert created["revision"]["number"] == 1 and created["revision"]["author"] == "ines"
    wait_for(client, created["job"], viewer)
    after = client.get(f"/api/models/{model_id}", headers=viewer).json()["georeference"]
    assert after["altitude_m"] == pytest.approx(before["altitude_m"] + 0.35, abs=1e-9)
    assert after["azimuth_deg"] == pytest.approx((before["azimuth_deg"] + 0.2) % 360, abs=1e-9)
    assert (after["latitude_deg"], after["longitude_deg"]) == (before["latitude_deg"], before["longitude_deg"])
    # The nearby search (what the AR pages ask) gives the corrected model to a viewer too.
    near = client.get("/api/models/nearby", params={"lat": before["latitude_deg"], "lon": before["longitude_deg"]}, headers=viewer).json()
    assert next(n for n in near["data"] if n["model"]["id"] == model_id)["model"]["georeference"]["altitude_m"] == after["altitude_m"]

    listed = client.get(f"/api/models/{model_id}/georeference/revisions", headers=viewer).json()
    assert listed["count"] == 1
    rev = listed["data"][0]
    assert rev["kind"] == "correction" and rev["author"] == "ines" and rev["reverts"] is None and rev["reverted_by"] is None
    assert rev["height_offset_m"] == 0.35 and rev["yaw_offset_deg"] == 0.2
    assert rev["registration"] == REGISTRATION
    assert rev["previous"]["altitude_m"] == before["altitude_m"] and rev["georeference"]["altitude_m"] == after["altitude_m"]

    # The provenance is in the graph, in PROV terms, where a SPARQL reader of the scene (a viewer
    # of its organisation) finds it.
    answer = client.post("/sparql", headers={**viewer, "Accept": "application/sparql-results+json"}, data={"query": f"""
PREFIX prov: <{vocab.PROV}> PREFIX c: <{vocab.CAMPATA}>
SELECT ?who ?when ?prev ?mode WHERE {{ GRAPH <{revisions_graph_iri(model_id)}> {{
  ?r a c:GeoreferenceRevision ; c:ofModel <{vocab.model_iri(model_id)}> ; prov:wasAttributedTo ?who ;
     prov:generatedAtTime ?when ; c:previousAltitudeM ?prev ; c:registrationMode ?mode }} }}"""})
    assert answer.status_code == 200, answer.text
    rows = answer.json()["results"]["bindings"]
    assert len(rows) == 1
    assert rows[0]["who"]["value"] == vocab.user_iri("ines") and rows[0]["mode"]["value"] == "rtk"
    assert float(rows[0]["prev"]["value"]) == before["altitude_m"] and rows[0]["when"]["value"] == rev["created_at"]

    # Deleting the model takes its revisions with it.
    assert client.delete(f"/api/models/{model_id}", headers=manager).status_code == 204
    assert revisions_graph_iri(model_id) not in app.state.platform.graph.named_graphs()


def test_a_viewer_cannot_correct_and_a_stale_correction_is_refused(env):
    client, app, info, inspector, viewer, manager = env
    model_id = info["model_id"]
    before = client.get(f"/api/models/{model_id}", headers=viewer).json()["georeference"]
    refused = client.post(f"/api/models/{model_id}/georeference/corrections", headers=viewer,
                          json={"height_offset_m": 0.1, "expected_revision": 0})
    assert refused.status_code == 403
    first = client.post(f"/api/models/{model_id}/georeference/corrections", headers=inspector,
                        json={"height_offset_m": 0.1, "expected_revision": 0})
    assert first.status_code == 201
    wait_for(client, first.json()["job"], viewer)
    # A second inspector who still sees revision 0.
    stale = client.post(f"/api/models/{model_id}/georeference/corrections", headers=inspector,
                        json={"height_offset_m": -0.2, "expected_revision": 0})
    assert stale.status_code == 409 and "revision 1" in stale.json()["detail"]
    for bad in ({"height_offset_m": 35.0, "expected_revision": 1}, {"height_offset_m": 0, "expected_revision": 1},
                {"height_offset_m": 0.1, "yaw_offset_deg": 45, "expected_revision": 1}):
        assert client.post(f"/api/models/{model_id}/georeference/corrections", headers=inspector, json=bad).status_code == 422
    after = client.get(f"/api/models/{model_id}", headers=viewer).json()["georeference"]
    assert after["altitude_m"] == pytest.approx(before["altitude_m"] + 0.1, abs=1e-9)
    assert client.get(f"/api/models/{model_id}/georeference/revisions", headers=viewer).json()["count"] == 1


def test_a_manager_reverts_the_correction_in_force_to_the_exact_previous_georeference(env):
    client, app, info, inspector, viewer, manager = env
    model_id = info["model_id"]
    before = client.get(f"/api/models/{model_id}", headers=viewer).json()["georeference"]
    made = client.post(f"/api/models/{model_id}/georeference/corrections", headers=inspector,
                       json={"height_offset_m": -0.42, "yaw_offset_deg": -0.3, "expected_revision": 0}).json()
    wait_for(client, made["job"], viewer)
    assert client.post(f"/api/models/{model_id}/georeference/revisions/1/revert", headers=inspector,
                       json={"expected_revision": 1}).status_code == 403
    reverted = client.post(f"/api/models/{model_id}/georeference/revisions/1/revert", headers=manager, json={"expected_revision": 1})
    assert reverted.status_code == 201, reverted.text
    assert reverted.json()["revision"]["kind"] == "revert" and reverted.json()["revision"]["reverts"] == 1
    wait_for(client, reverted.json()["job"], viewer)
    after = client.get(f"/api/models/{model_id}", headers=viewer).json()["georeference"]
    for k in ("latitude_deg", "longitude_deg", "altitude_m", "azimuth_deg", "scale"):
        assert after[k] == before[k], k
    listed = client.get(f"/api/models/{model_id}/georeference/revisions", headers=viewer).json()["data"]
    assert [(r["number"], r["kind"], r["author"], r["reverted_by"]) for r in listed] == [(2, "revert", "mara", None), (1, "correction", "ines", 2)]
    # Revision 1 is no longer in force: reverting it again is refused.
    again = client.post(f"/api/models/{model_id}/georeference/revisions/1/revert", headers=manager, json={"expected_revision": 2})
    assert again.status_code == 409
