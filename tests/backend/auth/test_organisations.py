"""Organisations kept apart: what another organisation's manager sees of the demo viaduct (nothing),
where their uploads go, what platform admins manage, and the migration of an installation made
before organisations."""

from __future__ import annotations

import sqlite3
from pathlib import Path

import pytest

from campata import vocab
from campata.auth import AuthStore, OrganisationInUseError, Role
from campata.auth.testing import bearer
from campata.config import Settings
from campata.index import open_index
from campata.services import access, catalogue

from tests.backend.api.test_sessions import session_log
from tests.backend.auth.conftest import World
from tests.backend.images.test_api import pier_photo


def _names(answer) -> set[str]:
    assert answer.status_code == 200, answer.text
    return {s["name"] for s in answer.json()["data"]}


def test_each_organisation_lists_its_own_scenes_only(world: World):
    client, h = world.client, world.headers
    assert "Volto Santo" in _names(client.get("/api/scenes", headers=h["viewer"]))
    assert "Elsewhere" not in _names(client.get("/api/scenes", headers=h["viewer"]))
    assert _names(client.get("/api/scenes", headers=h["other manager"])) == {"Elsewhere"}
    assert {"Volto Santo", "Elsewhere"} <= _names(client.get("/api/scenes", headers=h["admin"]))
    roles = {(s["name"], s["organisation"], s["your_role"]) for s in client.get("/api/scenes", headers=h["inspector"]).json()["data"]}
    assert ("Volto Santo", "default", "inspector") in roles
    assert client.get(f"/api/scenes/{world.ids['other_scene_id']}", headers=h["admin"]).json()["your_role"] == "admin"


def test_another_organisation_finds_no_model_photo_or_session_of_the_viaduct(world: World):
    client, h, g = world.client, world.headers, world.ids["georeference"]
    near = {"lat": g["latitude_deg"], "lon": g["longitude_deg"]}
    mine = client.get("/api/models/nearby", params=near, headers=h["viewer"]).json()
    assert world.ids["model_id"] in {n["model"]["id"] for n in mine["data"]}
    assert client.get("/api/models/nearby", params=near, headers=h["other manager"]).json()["count"] == 0
    for params in ({}, {"element": world.ids["global_id"]}, {"model_id": world.ids["model_id"]},
                   {"scene_id": world.ids["scene_id"]}, {"bbox": f"{g['longitude_deg'] - 1},{g['latitude_deg'] - 1},"
                                                            f"{g['longitude_deg'] + 1},{g['latitude_deg'] + 1}"}):
        assert client.get("/api/images", params=params, headers=h["viewer"]).json()["count"] >= 1, params
        assert client.get("/api/images", params=params, headers=h["other manager"]).json()["count"] == 0, params
    assert client.get("/api/sessions", headers=h["viewer"]).json()["count"] >= 1
    assert client.get("/api/sessions", headers=h["other manager"]).json()["count"] == 0
    assert client.get(f"/api/images/{world.ids['image_id']}/file/original", headers=h["other manager"]).status_code == 404


def test_the_graphs_another_organisation_may_query_leave_out_the_viaduct(world: World):
    graph = world.platform.graph
    scene, model = vocab.scene_iri(world.ids["scene_id"]), vocab.model_iri(world.ids["model_id"])
    other = world.platform.auth.get_user("other-manager")
    viewer = world.platform.auth.get_user("viewer")
    assert {scene, model} <= access.readable_graphs(graph, viewer)
    assert vocab.scene_iri(world.ids["other_scene_id"]) not in access.readable_graphs(graph, viewer)
    assert access.readable_graphs(graph, other) == {vocab.scene_iri(world.ids["other_scene_id"])}
    query = {"query": "SELECT * WHERE { ?s ?p ?o } LIMIT 1", "named-graph-uri": model}
    refused = world.client.get("/sparql", params=query, headers={**world.headers["other manager"],
                                                                   "Accept": "application/sparql-results+json"})
    assert refused.status_code == 403


def _sparql(world: World, caller: str, query: str):
    return world.client.post("/sparql", data={"query": query},
                             headers={**world.headers[caller], "Accept": "application/sparql-results+json"})


def test_sparql_reaches_only_the_callers_graphs_whatever_the_query_names(world: World):
    model, scene = vocab.model_iri(world.ids["model_id"]), vocab.scene_iri(world.ids["scene_id"])
    other_scene = vocab.scene_iri(world.ids["other_scene_id"])
    element = f'FILTER (STR(?o) = "{world.ids["global_id"]}")'
    asks = {
        "the default graph": f"ASK {{ ?s ?p ?o {element} }}",
        "GRAPH ?g": f"ASK {{ GRAPH ?g {{ ?s ?p ?o {element} }} }}",
        "GRAPH <model>": f"ASK {{ GRAPH <{model}> {{ ?s ?p ?o }} }}",
        "a property path": f"ASK {{ ?x (!<urn:x-none>)+ ?o {element} }}",
        "a sub-query": f"ASK {{ {{ SELECT ?o WHERE {{ GRAPH ?g {{ ?s ?p ?o }} }} }} {element} }}",
    }
    for what, query in asks.items():
        assert _sparql(world, "viewer", query).json()["boolean"] is True, what
        assert _sparql(world, "other manager", query).json()["boolean"] is False, what
        assert _sparql(world, "admin", query).json()["boolean"] is True, what
    graphs = "SELECT DISTINCT ?g WHERE { GRAPH ?g { ?s ?p ?o } }"
    listed = {b["g"]["value"] for b in _sparql(world, "other manager", graphs).json()["results"]["bindings"]}
    assert listed == {other_scene}
    assert {scene, model} <= {b["g"]["value"] for b in _sparql(world, "viewer", graphs).json()["results"]["bindings"]}
    # A query naming another organisation's graph is refused, as the protocol's dataset is.
    for query in (f"ASK FROM <{model}> {{ ?s ?p ?o }}", f"ASK FROM NAMED <{scene}> {{ GRAPH ?g {{ ?s ?p ?o }} }}",
                  f"PREFIX m: <{model[:-len(world.ids['model_id'])]}> ASK FROM m:{world.ids['model_id']} {{ ?s ?p ?o }}"):
        refused = _sparql(world, "other manager", query)
        assert refused.status_code == 403 and model in refused.text or scene in refused.text, query
    # Their own graph named in FROM is theirs to query, and only it.
    own = _sparql(world, "viewer", f"ASK FROM <{model}> {{ ?s ?p ?o {element} }}")
    assert own.status_code == 200 and own.json()["boolean"] is True
    assert _sparql(world, "viewer", f"ASK FROM <{scene}> {{ ?s ?p ?o {element} }}").json()["boolean"] is False


def test_a_photo_of_another_organisation_near_the_viaduct_stays_out_of_its_scene(world: World):
    client, h = world.client, world.headers
    data, _ = pier_photo(world.ids, seed=77)  # it would show pier P01 in the viaduct's scene
    answer = client.post("/api/images", headers=h["other manager"], files={"file": ("p.jpg", data, "image/jpeg")})
    assert answer.status_code == 201, answer.text
    photo = answer.json()
    assert photo["scene_id"] is None and photo["depicts"] == []  # the inbox, not the viaduct's scene
    assert client.get(f"/api/images/{photo['id']}", headers=h["viewer"]).status_code == 404
    assert client.get(f"/api/images/{photo['id']}", headers=h["other manager"]).status_code == 200
    into_viaduct = client.patch(f"/api/images/{photo['id']}", json={"scene_id": world.ids["scene_id"]},
                                headers=h["other manager"])
    assert into_viaduct.status_code == 404
    mine, _ = pier_photo(world.ids, seed=78)
    placed = client.post("/api/images", headers=h["inspector"], files={"file": ("p.jpg", mine, "image/jpeg")}).json()
    assert placed["scene_id"] == world.ids["scene_id"] and placed["depicts"]
    again = client.post("/api/images", headers=h["other manager"], files={"file": ("p.jpg", mine, "image/jpeg")})
    assert again.status_code == 409 and world.ids["scene_id"] not in again.text


def test_a_session_log_of_another_organisation_is_not_put_in_the_viaduct_scene(world: World):
    data = session_log(world.ids, n_frames=7)
    answer = world.client.post("/api/sessions", content=data, headers={
        **world.headers["other manager"], "Content-Type": "application/jsonl"})
    assert answer.status_code == 201, answer.text
    assert answer.json()["scene_id"] is None
    assert world.client.get(f"/api/sessions/{answer.json()['id']}", headers=world.headers["viewer"]).status_code == 404


def test_scene_names_are_unique_within_an_organisation_only(world: World):
    client, h = world.client, world.headers
    twin = client.post("/api/scenes", json={"name": "volto santo"}, headers=h["other manager"])
    assert twin.status_code == 201 and twin.json()["organisation"] == "other"
    assert client.post("/api/scenes", json={"name": "VOLTO SANTO"}, headers=h["manager"]).status_code == 409
    elsewhere = client.post("/api/scenes", json={"name": "Not mine", "organisation": "default"},
                            headers=h["other manager"])
    assert elsewhere.status_code == 422
    by_admin = client.post("/api/scenes", json={"name": "Placed by an admin", "organisation": "other"},
                           headers=h["admin"])
    assert by_admin.status_code == 201 and by_admin.json()["organisation"] == "other"


def test_a_member_removed_from_an_organisation_loses_its_scenes_at_once(world: World):
    client, h = world.client, world.headers
    assert client.put("/api/organisations/other/members/leaver", json={"role": "viewer"},
                      headers=h["admin"]).status_code == 404  # no such user yet
    assert client.post("/api/users", json={"name": "leaver", "role": "viewer"}, headers=h["admin"]).status_code == 201
    token = client.post("/api/users/leaver/tokens", json={}, headers=h["admin"]).json()["token"]
    scene = f"/api/scenes/{world.ids['scene_id']}"
    assert client.get(scene, headers=bearer(token)).status_code == 200
    moved = client.put("/api/organisations/other/members/leaver", json={"role": "inspector"}, headers=h["admin"])
    assert moved.status_code == 200
    assert {(m["organisation"], m["role"]) for m in moved.json()["memberships"]} == {
        ("default", "viewer"), ("other", "inspector")}
    assert client.delete("/api/organisations/default/members/leaver", headers=h["admin"]).status_code == 200
    assert client.get(scene, headers=bearer(token)).status_code == 404
    assert client.get(f"/api/scenes/{world.ids['other_scene_id']}", headers=bearer(token)).status_code == 200


def test_platform_admins_manage_organisations(world: World):
    client, h = world.client, world.headers
    created = client.post("/api/organisations", json={"id": "comune-napoli", "title": "Comune di Napoli"},
                          headers=h["admin"])
    assert created.status_code == 201, created.text
    assert client.post("/api/organisations", json={"id": "comune-napoli", "title": "Again"},
                       headers=h["admin"]).status_code == 409
    assert client.post("/api/organisations", json={"id": "Comune Napoli", "title": "x"},
                       headers=h["admin"]).status_code == 422
    assert client.post("/api/organisations", json={"id": "rlo", "title": "Ponte\u202egnp.exe"},
                       headers=h["admin"]).status_code == 422
    listed = {o["id"]: o for o in client.get("/api/organisations", headers=h["admin"]).json()["data"]}
    assert listed["comune-napoli"]["scene_count"] == 0 and listed["other"]["scene_count"] >= 1
    renamed = client.patch("/api/organisations/comune-napoli", json={"title": "Comune di Napoli (LL.PP.)"},
                           headers=h["admin"])
    assert renamed.json()["title"] == "Comune di Napoli (LL.PP.)"
    assert client.delete("/api/organisations/other", headers=h["admin"]).status_code == 409  # holds scenes
    assert client.delete("/api/organisations/default", headers=h["admin"]).status_code == 409
    assert client.delete("/api/organisations/comune-napoli", headers=h["admin"]).status_code == 204
    assert client.get("/api/organisations/comune-napoli", headers=h["admin"]).status_code == 404


def test_the_default_organisation_cannot_be_removed(auth_store: AuthStore):
    with pytest.raises(OrganisationInUseError):
        auth_store.delete_organisation("default", scene_count=0)


# ---- migration of an installation made before organisations --------------------------------------

_OLD_AUTH = """
CREATE TABLE auth_users (id INTEGER PRIMARY KEY, name TEXT NOT NULL UNIQUE,
    role TEXT NOT NULL CHECK (role IN ('viewer', 'inspector', 'manager', 'admin')), created_at TEXT NOT NULL);
CREATE TABLE auth_tokens (id INTEGER PRIMARY KEY, prefix TEXT NOT NULL UNIQUE, digest TEXT NOT NULL,
    user_id INTEGER NOT NULL REFERENCES auth_users(id) ON DELETE CASCADE, label TEXT NOT NULL DEFAULT '',
    created_at TEXT NOT NULL, expires_at TEXT, revoked_at TEXT, last_used_at TEXT);
CREATE TABLE scenes (id TEXT PRIMARY KEY, name TEXT NOT NULL, name_key TEXT NOT NULL UNIQUE,
    description TEXT NOT NULL DEFAULT '', created_at TEXT NOT NULL);
"""
"""The tables as an installation before organisations made them (commit 16c244d)."""


def _old_installation(path: Path, pepper: str) -> dict[str, str]:
    from campata.auth.tokens import new_token, parse_token, token_digest

    tokens = {name: new_token() for name in ("ada", "ines", "root")}
    path.parent.mkdir(parents=True, exist_ok=True)
    with sqlite3.connect(path) as db:
        db.executescript(_OLD_AUTH)
        for i, (name, role) in enumerate((("ada", "viewer"), ("ines", "inspector"), ("root", "admin")), 1):
            db.execute("INSERT INTO auth_users VALUES (?, ?, ?, '2026-01-01T00:00:00+00:00')", (i, name, role))
            db.execute("INSERT INTO auth_tokens (prefix, digest, user_id, created_at) VALUES (?, ?, ?, ?)",
                       (parse_token(tokens[name]), token_digest(tokens[name], pepper), i, "2026-01-01T00:00:00+00:00"))
        db.execute("INSERT INTO scenes VALUES ('s1', 'Volto Santo', 'volto santo', '', '2026-01-01T00:00:00.000Z')")
    return tokens


def test_an_installation_made_before_organisations_opens_with_everything_in_the_default_one(settings: Settings):
    tokens = _old_installation(settings.index_path, settings.secret_key)
    store = AuthStore.open(settings)
    try:
        ada, ines, root = (store.authenticate(tokens[n]) for n in ("ada", "ines", "root"))
        assert [(m.organisation, m.role) for m in ada.memberships] == [("default", Role.VIEWER)]
        assert [(m.organisation, m.role) for m in ines.memberships] == [("default", Role.INSPECTOR)]
        assert root.platform_admin and root.memberships == () and root.role is Role.ADMIN
        assert [o.id for o in store.list_organisations()] == ["default"]
    finally:
        store.close()
    again = AuthStore.open(settings)  # a second process opening it finds the migration done
    assert again.authenticate(tokens["ines"]).memberships == ines.memberships
    again.close()
    index = open_index(settings.index_path)
    try:
        (scene,) = index.list_scenes()
        assert (scene.id, scene.name, scene.organisation) == ("s1", "Volto Santo", "default")
        assert index.list_scenes(["other"]) == []
    finally:
        index.close()


def test_a_scene_graph_written_before_organisations_reads_back_in_the_default_one(tmp_path: Path):
    from campata.stores.graph.embedded import EmbeddedGraphStore

    graph = EmbeddedGraphStore(tmp_path / "graph")
    try:
        old = [line for line in catalogue.scene_triples(_scene("s1", "default"))
               if "organisation" not in line]
        graph.update(f"INSERT DATA {{ GRAPH <{vocab.scene_iri('s1')}> {{ {' '.join(old)} }} }}")
        catalogue.insert_scene(graph, _scene("s2", "anas"))
        assert {s.id: s.organisation for s in catalogue.read_scenes(graph)} == {"s1": "default", "s2": "anas"}
    finally:
        graph.close()


def _scene(scene_id: str, organisation: str):
    from campata.index import SceneRecord

    return SceneRecord(id=scene_id, name=f"Scene {scene_id}", description="", created_at="2026-01-01T00:00:00.000Z",
                       organisation=organisation)
