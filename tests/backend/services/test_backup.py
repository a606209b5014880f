"""``backup`` / ``restore`` on both pairings of stores (embedded graph + filesystem lake, Oxigraph
server + MinIO): a backup of a quiet platform restores into fresh stores with every count and
content hash equal, index records included; a backup taken while photos keep being ingested
restores to a consistent platform (fsck clean) holding every photo acknowledged before it began."""

from __future__ import annotations

import contextlib
import hashlib
import threading
import uuid
from pathlib import Path

import pytest

from campata import vocab
from campata.services import backup as backup_service
from campata.services import fsck
from campata.services import models as model_service
from campata.services import scenes as scene_service
from campata.services.images import image_store, ingest_image
from tests.backend.images.conftest import gps_exif, jpeg_bytes
from tests.backend.servers import oxigraph_server
from tests.backend.services.helpers import HOUSE_SAMPLE, spool


def _photo(n: int) -> bytes:
    return jpeg_bytes((160 + 4 * n, 120), exif=gps_exif(alt=(50 + n, 1)))


def snapshot(p, tmp: Path) -> dict:
    """Every graph's triple count and hash, every lake object's hash, every index record."""
    tmp.mkdir(parents=True, exist_ok=True)
    graphs = {}
    for i, iri in enumerate(p.graph.named_graphs()):
        p.graph.dump_graph(iri, tmp / f"{i}.nt")
        graphs[iri] = backup_service.graph_digest(tmp / f"{i}.nt")
    objects = {info.key: hashlib.sha256(p.lake.get_bytes(info.key)).hexdigest() for info in p.lake.list("")}
    records, _ = image_store(p).query(limit=100_000)
    return {"graphs": graphs, "objects": objects, "photos": {r.sha256: r for r in records},
            "models": {m.id: m for m in p.index.list_models(include_hidden=True)},
            "scenes": p.index.list_scenes()}


@pytest.fixture
def fresh_stores(request, tmp_path: Path, minio_endpoint):
    """A factory of new, empty stores of the given pairing (one more Oxigraph server each time)."""
    from campata.stores.graph.embedded import EmbeddedGraphStore
    from campata.stores.graph.remote import RemoteGraphStore
    from campata.stores.lake.filesystem import FilesystemLake
    from campata.stores.lake.s3 import S3Lake

    with contextlib.ExitStack() as stack:
        def make(kind: str, name: str):
            if kind == "embedded+file":
                return EmbeddedGraphStore(None), FilesystemLake(tmp_path / name / "lake")
            endpoint = stack.enter_context(oxigraph_server(tmp_path / name / "oxigraph"))
            graph = RemoteGraphStore(*endpoint, timeout_s=30.0)
            stack.callback(graph.close)
            lake = S3Lake(*minio_endpoint, f"restore-{uuid.uuid4().hex[:16]}", secure=False)
            stack.callback(lambda: (lake.delete_prefix(""), lake.remove_bucket()))
            return graph, lake

        yield make


def test_backup_online_and_restore_into_fresh_stores(any_platform, request, make_platform, fresh_stores,
                                                      shared_data: Path, tmp_path: Path) -> None:
    kind = request.node.callspec.params["any_platform"]
    p = any_platform
    scene = scene_service.create_scene(p, "Houses")
    model, _ = model_service.import_file(p, scene.id, spool(p, shared_data / HOUSE_SAMPLE),
                                         georeference={"latitude_deg": 40.87, "longitude_deg": 14.25,
                                                       "altitude_m": 30.0, "azimuth_deg": 10.0})
    assert p.jobs.wait(model.job_id, timeout_s=120).status == "done"
    for n in range(8):
        ingest_image(p, _photo(n), filename=f"p{n}.jpg")

    # a quiet platform: the restore equals the source, count for count and hash for hash
    quiet = backup_service.backup(p, tmp_path / "quiet")
    source = snapshot(p, tmp_path / "source-dump")
    assert quiet.index["photos"] == 8 and quiet.index["models"] == 1
    assert {g["iri"]: (g["triples"], g["sha256"]) for g in quiet.graphs} == source["graphs"]
    assert {o["key"]: o["sha256"] for o in quiet.objects} == source["objects"]
    graph, lake = fresh_stores(kind, "restored-quiet")
    target = make_platform(graph, lake, start_jobs=False, data_dir=tmp_path / "restored-quiet" / "data")
    report = backup_service.restore(target, tmp_path / "quiet")
    assert report.settled == []
    assert snapshot(target, tmp_path / "restored-dump") == source
    assert fsck.check(target).clean

    # online: photos keep arriving while the backup runs
    before = set(source["photos"])
    stop, ingested = threading.Event(), []

    def keep_ingesting() -> None:
        n = 100
        while not stop.is_set():
            ingested.append(ingest_image(p, _photo(n), filename=f"p{n}.jpg").record.sha256)
            n += 1

    worker = threading.Thread(target=keep_ingesting)
    worker.start()
    try:
        online = backup_service.backup(p, tmp_path / "online")
    finally:
        stop.set()
        worker.join(60)
    assert ingested, "photos were ingested during the backup"
    graph, lake = fresh_stores(kind, "restored-online")
    target = make_platform(graph, lake, start_jobs=False, data_dir=tmp_path / "restored-online" / "data")
    backup_service.restore(target, tmp_path / "online")
    assert fsck.check(target).clean
    restored = snapshot(target, tmp_path / "restored-online-dump")
    assert before <= set(restored["photos"]) and online.index["photos"] <= len(restored["photos"])
    for sha in before:
        assert restored["photos"][sha] == source["photos"][sha]
        assert restored["objects"][source["photos"][sha].original_key] == source["objects"][source["photos"][sha].original_key]
    assert restored["models"] == source["models"]


def test_a_statement_longer_than_the_graph_stores_rdf_parser_reads_is_restored(any_platform, request, make_platform,
                                                                                 fresh_stores, tmp_path: Path) -> None:
    """A session whose device record is 17 MiB, as platforms stored it before session uploads
    refused meta fields over 64 KiB: written by SPARQL Update, whose parser has no bound, but longer
    than the 16 MiB statement the stores' N-Triples loader reads (it failed the restore with
    "Reached the buffer maximal size"). The restore loads it whole."""
    import json

    from campata.services import sessions

    kind = request.node.callspec.params["any_platform"]
    p = any_platform
    device = {"userAgent": "u" * (17 * 1024 * 1024)}
    meta = {"type": "meta", "format": "campata-session", "version": 1, "source": "device", "device": {"userAgent": "u"}}
    log = (json.dumps(meta) + "\n" + json.dumps({"type": "xr", "t": 1.0}) + "\n").encode()
    stored, _ = sessions.create_session(p, log, author="ines")
    session, predicate = f"<{sessions.session_iri(stored.id)}>", f"<{vocab.CAMPATA}device>"
    p.graph.update(f"DELETE WHERE {{ GRAPH <{sessions.SESSIONS_GRAPH}> {{ {session} {predicate} ?d }} }}")
    p.graph.update(f"INSERT DATA {{ GRAPH <{sessions.SESSIONS_GRAPH}> {{ {session} {predicate} "
                   f"{json.dumps(json.dumps(device, sort_keys=True))}^^<{vocab.RDF}JSON> }} }}")
    ingest_image(p, _photo(1), filename="p.jpg")
    backup_service.backup(p, tmp_path / "b")
    source = snapshot(p, tmp_path / "source-dump")
    graph, lake = fresh_stores(kind, "restored")
    target = make_platform(graph, lake, start_jobs=False, data_dir=tmp_path / "restored" / "data")
    backup_service.restore(target, tmp_path / "b")
    assert snapshot(target, tmp_path / "restored-dump") == source
    # measured in the store: the remote store's client cannot parse a query answer holding it
    rows = target.graph.select(f"SELECT (STRLEN(STR(?d)) AS ?n) WHERE {{ GRAPH <{sessions.SESSIONS_GRAPH}> {{"
                               f" <{sessions.session_iri(stored.id)}> <{vocab.CAMPATA}device> ?d }} }}")
    assert [int(r["n"]) for r in rows] == [len(json.dumps(device, sort_keys=True))]
    assert fsck.check(target).clean


def test_a_damaged_backup_or_a_platform_that_is_not_empty_is_refused(platform, tmp_path: Path) -> None:
    ingest_image(platform, _photo(1), filename="p.jpg")
    manifest = backup_service.backup(platform, tmp_path / "b")
    with pytest.raises(backup_service.BackupError, match="not empty"):
        backup_service.backup(platform, tmp_path / "b")
    with pytest.raises(backup_service.BackupError, match="not empty"):
        backup_service.restore(platform, tmp_path / "b")
    damaged = tmp_path / "b" / "lake" / manifest.objects[0]["key"]
    damaged.write_bytes(damaged.read_bytes()[:-10])
    with pytest.raises(backup_service.BackupError, match="does not match its manifest"):
        backup_service.verify(tmp_path / "b", manifest)


def test_campata_backup_asks_the_serving_platform_and_campata_restore_loads_it(tmp_path: Path) -> None:
    """The embedded store is held by ``campata serve``: the backup goes through it while photos
    are uploaded, and restores into a new data directory with the photos acknowledged before it."""
    import subprocess

    import httpx

    from campata.auth.roles import Role
    from campata.auth.testing import bearer, create_user_with_token
    from campata.platform import open_platform
    from tests.backend.jobs.test_dead_processes import CAMPATA, REPO, _env
    from tests.backend.servers import campata_server
    from tests.backend.services.helpers import settings_for

    data = tmp_path / "data"
    settings = settings_for(data)
    open_platform(settings, start_jobs=False).close()
    create_user_with_token(settings, "ada", Role.ADMIN)
    _, token = create_user_with_token(settings, "ines", Role.INSPECTOR)
    acknowledged: set[str] = set()
    with campata_server(tmp_path, {"CAMPATA_DATA_DIR": str(data), "CAMPATA_SECRET_KEY": settings.secret_key}) as server:
        with httpx.Client(base_url=server.url, headers=bearer(token), timeout=30) as client:
            for n in range(6):
                r = client.post("/api/images", files={"file": ("p.jpg", _photo(200 + n), "image/jpeg")})
                assert r.status_code == 201
                acknowledged.add(r.json()["id"])
            backup = subprocess.Popen([str(CAMPATA), "backup", str(tmp_path / "b")], cwd=REPO, env=_env(data),
                                      stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
            n = 300
            while backup.poll() is None:  # the platform keeps serving meanwhile
                assert client.post("/api/images", files={"file": ("p.jpg", _photo(n), "image/jpeg")}).status_code == 201
                n += 1
            out, err = backup.communicate()
    assert backup.returncode == 0, out + err
    assert "held by campata serve" in out and "backed up" in out
    restored = tmp_path / "restored"
    r = subprocess.run([str(CAMPATA), "restore", str(tmp_path / "b")], cwd=REPO, env=_env(restored),
                       capture_output=True, text=True, timeout=120)
    assert r.returncode == 0, r.stdout + r.stderr
    p = open_platform(settings_for(restored), start_jobs=False, recover=False)
    try:
        assert acknowledged <= image_store(p).known_hashes()
        assert fsck.check(p).clean
    finally:
        p.close()
