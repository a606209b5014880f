"""``campata fsck`` finds each kind of mismatch between lake, graph and index, made by real store
operations (the traces of crashes and of older bugs), and ``--repair`` mends every one of them:
afterwards the check is clean and what was repaired equals what was there before the damage."""

from __future__ import annotations

import dataclasses
import hashlib
import json
from pathlib import Path

from typer.testing import CliRunner

from campata import vocab
from campata.cli import app
from campata.platform import open_platform
from campata.services import fsck
from campata.services import models as model_service
from campata.services import scenes as scene_service
from campata.services import sessions
from campata.services.image_graph import graph_iri
from campata.services.images import image_store, ingest_image, lake_keys
from tests.backend.images.conftest import gps_exif, jpeg_bytes
from tests.backend.services.helpers import HOUSE_SAMPLE, TEST_PEPPER, settings_for, spool
from tests.backend.services.test_image_recovery import _crash

C = vocab.CAMPATA


def _metadata(p, sha: str, scene_id) -> str:
    rows = p.graph.select(f"SELECT ?m WHERE {{ GRAPH <{graph_iri(scene_id)}> {{ <{vocab.image_iri(sha)}> <{C}metadata> ?m }} }}")
    return [str(r["m"]) for r in rows]


def _fsck(data: Path, *args: str):
    return CliRunner().invoke(app, ["fsck", *args], env={"CAMPATA_DATA_DIR": str(data), "CAMPATA_SECRET_KEY": TEST_PEPPER})


def test_fsck_finds_every_kind_of_mismatch_and_repair_mends_them(shared_data: Path, tmp_path: Path) -> None:
    data = tmp_path / "data"
    photos = [jpeg_bytes((96 + 8 * i, 64), exif=gps_exif(alt=(100 + i, 1))) for i in range(5)]
    shas = [hashlib.sha256(b).hexdigest() for b in photos]
    half = tmp_path / "half.jpg"
    half.write_bytes(jpeg_bytes((200, 100), exif=gps_exif()))
    p = open_platform(settings_for(data), start_jobs=True, isolate_jobs=False)
    try:
        for i, body in enumerate(photos):
            ingest_image(p, body, filename=f"p{i}.jpg")
        scene = scene_service.create_scene(p, "Houses")
        model, _ = model_service.import_file(p, scene.id, spool(p, shared_data / HOUSE_SAMPLE),
                                             georeference={"latitude_deg": 45.0, "longitude_deg": 7.6,
                                                           "altitude_m": 240.0, "azimuth_deg": 0.0})
        assert p.jobs.wait(model.job_id, timeout_s=120).status == "done"
    finally:
        p.close()
    assert _fsck(data).exit_code == 0
    half_sha = _crash(data, half, "graph")  # a photo half-written by a process killed after the graph write

    p = open_platform(settings_for(data), start_jobs=False, recover=False, upgrade_graphs=False)
    try:
        store = image_store(p)
        before = {sha: store.get(sha) for sha in shas}
        metadata_before = _metadata(p, shas[2], None)
        thumb_before = p.lake.get_bytes(lake_keys(shas[3])["thumbnail"])
        store.delete(shas[0])                                                   # image-not-indexed
        img1 = f"<{vocab.image_iri(shas[1])}>"
        p.graph.update(f"INSERT DATA {{ GRAPH <{graph_iri(None)}> {{ {img1} <{vocab.DCTERMS}dateSubmitted>"
                       f" \"2020-01-01T00:00:00.000Z\"^^<{vocab.XSD}dateTime> }} }}")   # image-duplicate-value
        p.graph.update(f"DELETE WHERE {{ GRAPH ?g {{ <{vocab.image_iri(shas[2])}> ?p ?o }} }}")  # image-not-in-graph
        p.lake.delete(lake_keys(shas[3])["thumbnail"])                          # image-missing-object
        orphan = lake_keys("ab" * 32)["original"]
        p.lake.put_bytes(orphan, photos[4], "image/jpeg")                       # orphan-image-object
        p.graph.update(f"INSERT DATA {{ GRAPH <{vocab.model_iri('gone')}> {{ <urn:x> <urn:y> <urn:z> }} }}")
        p.graph.drop_graph(vocab.model_iri(model.id))                           # model-without-graph
        stray_ifc = model_service.source_key_for("cd" * 32)
        p.lake.put_bytes(stray_ifc, b"ISO-10303-21;", "application/x-step")    # orphan-model-object
    finally:
        p.close()

    found = _fsck(data)
    assert found.exit_code == 1, found.output
    for kind in ("open-ingest", "image-not-indexed", "image-duplicate-value", "image-not-in-graph",
                 "image-missing-object", "orphan-image-object", "orphan-model-graph", "model-without-graph",
                 "orphan-model-object"):
        assert f"{kind}: 1" in found.stdout, (kind, found.stdout)
    assert "run 'campata fsck --repair'" in found.stdout
    p = open_platform(settings_for(data), start_jobs=False, recover=False, upgrade_graphs=False)
    try:
        report = fsck.check(p)
        assert sorted(pr.kind for pr in report.problems) == sorted(
            ["open-ingest", "image-not-indexed", "image-duplicate-value", "image-not-in-graph", "image-missing-object",
             "orphan-image-object", "orphan-model-graph", "model-without-graph", "orphan-model-object"])
        assert {pr.subject for pr in report.problems if pr.kind.startswith("image-")} == set(shas[:4])
    finally:
        p.close()

    repaired = _fsck(data, "--repair")
    assert repaired.exit_code == 0, repaired.output
    assert repaired.stdout.rstrip().endswith("clean: lake, graph and index agree")
    p = open_platform(settings_for(data), start_jobs=False, recover=False, upgrade_graphs=False)
    try:
        store = image_store(p)
        assert fsck.check(p).clean
        for sha in shas:
            assert store.get(sha) == before[sha], sha  # index rows rebuilt, records unchanged
        assert _metadata(p, shas[2], None) == metadata_before
        assert p.lake.get_bytes(lake_keys(shas[3])["thumbnail"]) == thumb_before
        submitted = p.graph.select(f"SELECT ?d WHERE {{ GRAPH ?g {{ {img1} <{vocab.DCTERMS}dateSubmitted> ?d }} }}")
        assert len(submitted) == 1 and str(submitted[0]["d"]).startswith(before[shas[1]].uploaded_at[:19])
        assert not store.exists(half_sha) and all(p.lake.stat(k) is None for k in lake_keys(half_sha).values())
        assert p.lake.stat(orphan) is None and p.lake.stat(stray_ifc) is None
        assert vocab.model_iri("gone") not in p.graph.named_graphs()
        requeued = p.index.get_model(model.id)
        assert requeued.status == "queued" and p.index.get_job(requeued.job_id).status == "queued"
    finally:
        p.close()


def _session_log(n: int) -> bytes:
    lines = [{"type": "meta", "format": "campata-session", "version": 1, "source": "device"},
             {"type": "fix", "t": 1.0, "lat": 45.0 + n / 1000, "lon": 7.6, "alt": 240.0, "hacc": 0.02, "fix": "fixed"},
             {"type": "xr", "t": 1.5 + n}]
    return "".join(json.dumps(x) + "\n" for x in lines).encode()


def test_fsck_finds_the_session_mismatches_and_repair_mends_them(tmp_path: Path) -> None:
    """A session whose log went missing, one recorded twice by two uploads of the same log at once,
    and a log whose upload died before its record: found by the CLI; the repair keeps the earliest
    upload's date and one author, removes the lost record, and the orphan log only once it is old."""
    data = tmp_path / "data"
    p = open_platform(settings_for(data), start_jobs=False)
    try:
        lost, twice, kept = (sessions.create_session(p, _session_log(n), author=f"ines{n}")[0] for n in range(3))
        p.lake.delete(sessions.lake_key(lost.id))                                   # session-without-object
        second = dataclasses.replace(twice, author="vito", uploaded_at="2099-01-01T00:00:00.000Z")
        p.graph.update(f"INSERT DATA {{ GRAPH <{sessions.SESSIONS_GRAPH}> {{\n"      # session-duplicate-value
                       + "\n".join(sessions._triples(second)) + "\n} }")
        orphan_log = _session_log(3)
        orphan = sessions.lake_key(hashlib.sha256(orphan_log).hexdigest())
        p.lake.put_bytes(orphan, orphan_log, "application/jsonl")                   # orphan-session-object
    finally:
        p.close()

    found = _fsck(data)
    assert found.exit_code == 1, found.output
    for kind in ("session-without-object", "session-duplicate-value", "orphan-session-object"):
        assert f"{kind}:" in found.stdout, (kind, found.stdout)
    assert "checked" in found.stdout and "3 sessions, 3 session objects" in found.stdout

    repaired = _fsck(data, "--repair")  # the orphan log was written a moment ago: an upload may finish it
    assert repaired.exit_code == 1, repaired.output
    assert f"left the session log {orphan}" in repaired.stdout
    p = open_platform(settings_for(data), start_jobs=False, recover=False, upgrade_graphs=False)
    try:
        assert [pr.kind for pr in fsck.check(p).problems] == ["orphan-session-object"]
        assert p.lake.get_bytes(orphan) == orphan_log
        report = fsck.check(p)
        assert fsck.repair(p, report, upload_grace_s=0.0) == [f"removed the orphan session log {orphan}"]
        assert fsck.check(p).clean
        assert {s.id for s in sessions.list_sessions(p)} == {twice.id, kept.id}
        assert sessions.get_session(p, twice.id) == twice
        subject = f"<{sessions.session_iri(twice.id)}>"
        people = p.graph.select(f"SELECT ?p ?o WHERE {{ GRAPH <{sessions.SESSIONS_GRAPH}> {{ {subject} ?p ?o }}"
                                f" VALUES ?p {{ <{vocab.DCTERMS}creator> <{vocab.PROV}wasAttributedTo> }} }}")
        assert sorted(str(r["o"]) for r in people) == [vocab.user_iri("ines1")] * 2
        assert sessions.get_session(p, kept.id) == kept
    finally:
        p.close()
