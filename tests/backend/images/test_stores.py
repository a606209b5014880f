"""The ingest on every store implementation: embedded and remote (``oxigraph serve``) graph stores,
filesystem and S3 (real MinIO) lakes; all-or-nothing on each, presigned file URLs from S3."""

from __future__ import annotations

import httpx
import pytest
from fastapi.testclient import TestClient

from campata import vocab
from campata.auth.roles import Role
from campata.auth.testing import bearer, create_user_with_token
from campata.config import Settings
from campata.main import create_app

from .test_api import LakeFailingAfter, pier_photo, upload


@pytest.fixture
def swapped(demo_data, graph_store, lake):
    data_dir, info = demo_data
    settings = Settings(data_dir=data_dir, secret_key="an-images-test-pepper")
    _, token = create_user_with_token(settings, "ines", Role.INSPECTOR)
    app = create_app(settings)
    with TestClient(app) as client:
        platform = app.state.platform
        own_graph, own_lake = platform.graph, platform.lake
        platform.graph, platform.lake = graph_store, lake
        try:
            yield client, platform, info, bearer(token)
        finally:
            platform.graph, platform.lake = own_graph, own_lake


def test_ingest_is_all_or_nothing_on_each_graph_store_and_lake(swapped):
    client, platform, info, headers = swapped
    data, _ = pier_photo(info, seed=11)
    real = platform.lake
    platform.lake = LakeFailingAfter(real, ok_puts=1)
    try:
        failed = upload(client, headers, data)
    finally:
        platform.lake = real
    assert failed.status_code == 503
    assert list(real.list("images/")) == []
    assert not platform.graph.ask(f"ASK {{ ?i a <{vocab.CAMPATA}Image> }}")

    answer = upload(client, headers, data)
    assert answer.status_code == 201, answer.text
    img = answer.json()
    assert img["depicts"][0]["name"] == "Pier P01 stem 1"
    iri = vocab.image_iri(img["id"])
    assert platform.graph.ask(
        f"ASK {{ GRAPH <{vocab.scene_iri(info['scene_id'])}> {{ <{iri}> <{vocab.CAMPATA}depicts> ?e }} }}"
    )
    assert len(list(real.list("images/"))) == 3
    original = img["urls"]["original"]
    if real.presigned_url("probe") is not None:
        # S3: the client fetches the file straight from the lake with the presigned URL.
        assert original.startswith("http")
        assert httpx.get(original, timeout=10).content == data
    else:
        assert original == f"/api/images/{img['id']}/file/original"
        assert client.get(original, headers=headers).content == data


def test_deleting_a_photo_removes_it_from_each_graph_store_and_lake(swapped):
    from campata.images import service as image_service

    client, platform, info, headers = swapped
    scene_graph = vocab.scene_iri(info["scene_id"])
    before = platform.graph.triple_count(scene_graph)
    img = upload(client, headers, pier_photo(info, seed=12)[0]).json()
    assert platform.graph.triple_count(scene_graph) > before
    image_service.delete_image(platform, img["id"])
    assert platform.graph.triple_count(scene_graph) == before
    assert list(platform.lake.list("images/")) == []
