"""``campata serve`` with its knowledge graph on Apache Jena Fuseki (TDB2), the second SPARQL 1.1
server the remote store is tested on: the demo viaduct uploaded through the API is parsed into
Fuseki, the scene routes, the element route and ``/sparql`` answer from it as they do on the
embedded store, and deleting the scene removes its graphs from Fuseki.

Expected values are read from the same IFC file with ifcopenshell.
"""

from __future__ import annotations

import time
from pathlib import Path

import httpx
import ifcopenshell

from campata import vocab
from campata.auth.testing import bearer, create_user_with_token
from campata.stores.graph.remote import RemoteGraphStore
from tests.backend.fuseki import FusekiEndpoint
from tests.backend.servers import campata_server
from tests.backend.services.helpers import TEST_PEPPER, demo_viaduct_ifc, settings_for  # noqa: F401

IMPORT_TIMEOUT_S = 300.0


def _described_elements(f: ifcopenshell.file) -> dict[str, ifcopenshell.entity_instance]:
    """The elements the graph describes: every IfcElement but openings and virtual elements
    (campata.ifc2rdf.spatial), by GlobalId."""
    return {e.GlobalId: e for e in f.by_type("IfcElement")
            if not e.is_a("IfcFeatureElementSubtraction") and not e.is_a("IfcVirtualElement")}


def _wait_for_job(client: httpx.Client, job_id: str, headers: dict[str, str]) -> dict:
    deadline = time.monotonic() + IMPORT_TIMEOUT_S
    while True:
        job = client.get(f"/api/jobs/{job_id}", headers=headers).json()
        if job["status"] in ("done", "failed"):
            return job
        assert time.monotonic() < deadline, f"the import job did not finish in {IMPORT_TIMEOUT_S:g} s: {job}"
        time.sleep(0.2)


def test_the_platform_serves_the_demo_viaduct_from_fuseki(
    fuseki_endpoint: FusekiEndpoint, demo_viaduct_ifc: Path, tmp_path: Path  # noqa: F811
) -> None:
    fuseki = RemoteGraphStore(*fuseki_endpoint)
    fuseki.update("DROP SILENT ALL")
    graph_settings = {"graph": "sparql", "graph_query_url": fuseki_endpoint.query_url,
                      "graph_update_url": fuseki_endpoint.update_url, "graph_store_url": fuseki_endpoint.store_url}
    data = tmp_path / "data"
    settings = settings_for(data, **graph_settings)
    roles = {role: bearer(create_user_with_token(settings, f"{role}-user", role)[1])
             for role in ("viewer", "inspector", "manager")}
    env = {"CAMPATA_DATA_DIR": str(data), "CAMPATA_SECRET_KEY": TEST_PEPPER,
           **{f"CAMPATA_{key.upper()}": value for key, value in graph_settings.items()}}
    ifc = ifcopenshell.open(str(demo_viaduct_ifc))
    elements = _described_elements(ifc)

    with campata_server(tmp_path, env) as server, httpx.Client(base_url=server.url, timeout=60) as client:
        scene = client.post("/api/scenes", json={"name": "Volto Santo"}, headers=roles["manager"]).json()
        with open(demo_viaduct_ifc, "rb") as f:
            upload = client.post(f"/api/scenes/{scene['id']}/models", headers=roles["inspector"],
                                 files={"file": (demo_viaduct_ifc.name, f, "application/octet-stream")})
        assert upload.status_code == 202, upload.text
        model_id = upload.json()["id"]
        job = _wait_for_job(client, upload.json()["job_id"], roles["viewer"])
        assert job["status"] == "done", job

        # The graph is in Fuseki, and no embedded store was opened beside it.
        model_graph = vocab.model_iri(model_id)
        assert model_graph in fuseki.named_graphs()
        assert fuseki.triple_count(model_graph) > 10 * len(elements)
        assert not settings.graph_dir.exists()

        # The scene routes.
        (listed,) = client.get("/api/scenes", headers=roles["viewer"]).json()["data"]
        assert listed["id"] == scene["id"] and listed["model_count"] == 1
        (model,) = client.get(f"/api/scenes/{scene['id']}/models", headers=roles["viewer"]).json()["data"]
        assert model["id"] == model_id and model["status"] == "ready"
        assert model["element_count"] == len(elements)

        # An element of each class, as the IFC file describes it.
        seen: dict[str, ifcopenshell.entity_instance] = {}
        for e in elements.values():
            seen.setdefault(e.is_a(), e)
        for e in seen.values():
            got = client.get(f"/api/models/{model_id}/elements/{e.GlobalId}", headers=roles["viewer"])
            assert got.status_code == 200, got.text
            assert (got.json()["ifc_class"], got.json()["name"]) == (e.is_a(), e.Name)

        # /sparql: every element's GlobalId, in JSON and in CSV, and a syntax error saying where.
        query = (f"PREFIX bot: <{vocab.BOT}> PREFIX campata: <{vocab.CAMPATA}>\n"
                 "SELECT ?id WHERE { ?e a bot:Element ; campata:globalId ?id } ORDER BY ?id")
        answer = client.get("/sparql", params={"query": query}, headers=roles["viewer"])
        assert answer.status_code == 200, answer.text
        ids = [b["id"]["value"] for b in answer.json()["results"]["bindings"]]
        assert ids == sorted(elements)
        as_csv = client.post("/sparql", data={"query": query}, headers={**roles["viewer"], "Accept": "text/csv"})
        assert as_csv.text.splitlines() == ["id", *sorted(elements)]
        bad = client.get("/sparql", params={"query": "SELECT ?e WHERE { ?e a }"}, headers=roles["viewer"])
        assert bad.status_code == 400 and "line 1, column " in bad.json()["detail"]

        # Deleting the scene removes its graphs from Fuseki.
        assert client.delete(f"/api/scenes/{scene['id']}", headers=roles["manager"]).status_code == 204
        assert fuseki.named_graphs() == []
    fuseki.close()

