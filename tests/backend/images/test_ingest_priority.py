"""Uploads run their ingest (decode, web copy, thumbnail, placement, store writes) on threads of
their own at a lower CPU priority than the threads that serve reads, so that on a busy machine the
cores go to the reads first."""

from __future__ import annotations

import os
import sys
import threading

import pytest

from campata.api.routes import images as image_routes
from campata.services import images as image_service

from .test_api import app_env, pier_photo, upload  # noqa: F401 - the fixture


@pytest.mark.skipif(not sys.platform.startswith("linux"), reason="per-thread nice values are Linux's")
def test_an_upload_is_ingested_on_a_thread_of_lower_priority_than_the_serving_threads(app_env, monkeypatch):  # noqa: F811
    client, app, info, inspector, viewer = app_env
    seen: dict[str, int] = {}
    real_ingest = image_service.ingest_image

    def ingest_noting_the_thread(*args, **kwargs):
        seen["ingest"] = os.getpriority(os.PRIO_PROCESS, threading.get_native_id())
        seen["name"] = threading.current_thread().name
        return real_ingest(*args, **kwargs)

    monkeypatch.setattr(image_service, "ingest_image", ingest_noting_the_thread)
    answer = upload(client, inspector, pier_photo(info, seed=71)[0])
    assert answer.status_code == 201, answer.text
    serving = os.getpriority(os.PRIO_PROCESS, threading.get_native_id())
    assert seen["name"].startswith("campata-ingest")
    assert seen["ingest"] == min(19, serving + image_routes.INGEST_NICE)
    # the read that follows is served at the process's own priority, on another thread
    read_on: dict[str, int] = {}
    real_get = image_service.get_image

    def get_noting_the_thread(*args, **kwargs):
        read_on["nice"] = os.getpriority(os.PRIO_PROCESS, threading.get_native_id())
        return real_get(*args, **kwargs)

    monkeypatch.setattr(image_service, "get_image", get_noting_the_thread)
    assert client.get(f"/api/images/{answer.json()['id']}", headers=viewer).status_code == 200
    assert read_on["nice"] == serving
