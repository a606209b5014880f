"""Models use cases on real stores with real IFC files: import, parse job, georeference, delete,
rebuild, and the bad inputs of issue 2."""

from __future__ import annotations

import hashlib
import threading
from pathlib import Path

import pytest

from campata import vocab
from campata.demo.viaduct import DEMO_LATITUDE_DEG, DEMO_LONGITUDE_DEG
from campata.ifc.errors import UnsupportedSchemaError
from campata.platform import Platform
from campata.services import catalogue
from campata.services import models as model_service
from campata.services import scenes as scene_service
from campata.services.errors import (
    DeletionIncompleteError,
    InvalidGeoreferenceInputError,
    InvalidUploadError,
    ModelNotFoundError,
)
from campata.stores.graph.base import GraphStoreError
from campata.stores.lake.base import LakeError
from tests.backend.services.helpers import HOUSE_SAMPLE, NO_GEOMETRY_SAMPLE, DRAFT_SAMPLE, UTM_SAMPLE, spool


def _import(platform: Platform, path: Path, scene_id: str, **kw):
    model, created = model_service.import_file(platform, scene_id, spool(platform, path), **kw)
    if model.job_id:
        job = platform.jobs.wait(model.job_id, timeout_s=120)
        assert job.status == "done", job.message
    return platform.index.get_model(model.id, include_hidden=True), created


def _stored_keys(platform: Platform) -> list[str]:
    return sorted(o.key for o in platform.lake.list(""))


def _nothing_of_models(platform: Platform) -> None:
    assert platform.index.list_models(include_hidden=True) == []
    assert [k for k in _stored_keys(platform)] == []
    assert [g for g in platform.graph.named_graphs() if g.startswith("urn:campata:model:")] == []
    assert not platform.graph.ask(f"ASK {{ GRAPH ?g {{ ?m a <{vocab.CAMPATA}Model> }} }}")
    assert list(platform.tmp_dir.iterdir()) == []


def test_a_georeferenced_viaduct_is_imported_parsed_and_indexed(any_platform: Platform, viaduct_ifc: Path) -> None:
    p = any_platform
    scene = scene_service.create_scene(p, "Volto Santo")
    model, created = _import(p, viaduct_ifc, scene.id)
    assert created
    assert model.status == "ready", model.message
    assert model.ifc_schema == "IFC4X3_ADD2"
    assert model.sha256 == hashlib.sha256(viaduct_ifc.read_bytes()).hexdigest()
    assert model.georeference["source"] == "map_conversion"
    # the generator places the origin at the demo coordinates through an EPSG:32633 map conversion
    assert model.georeference["latitude_deg"] == pytest.approx(DEMO_LATITUDE_DEG, abs=1e-6)
    assert model.georeference["longitude_deg"] == pytest.approx(DEMO_LONGITUDE_DEG, abs=1e-6)
    e = model.extent
    assert e.min_lat < e.max_lat and e.min_lon < e.max_lon
    # the triple count is the model graph's, counted by the store
    assert model.triple_count == p.graph.triple_count(vocab.model_iri(model.id))
    boxes = p.index.element_boxes(model.id)
    assert 0 < len(boxes) <= model.element_count
    # the IFC file is in the lake under its hash, byte for byte
    assert p.lake.get_bytes(model.source_key) == viaduct_ifc.read_bytes()
    assert model.source_key.endswith(model.sha256 + ".ifc")
    # the catalogue entry in the scene graph says the same as the index
    assert p.graph.ask(
        f"ASK {{ GRAPH <{vocab.scene_iri(scene.id)}> {{ <{vocab.model_iri(model.id)}> "
        f"<{vocab.CAMPATA}status> \"ready\" ; <{vocab.CAMPATA}tripleCount> {model.triple_count} }} }}"
    )
    # and the proximity search finds it from the origin
    near = p.index.models_near(DEMO_LATITUDE_DEG, DEMO_LONGITUDE_DEG, 200.0)
    assert [n.model.id for n in near] == [model.id]


def test_the_same_file_twice_in_a_scene_gives_one_model(platform: Platform, shared_data: Path) -> None:
    scene = scene_service.create_scene(platform, "s")
    first, created1 = _import(platform, shared_data / UTM_SAMPLE, scene.id)
    second, created2 = model_service.import_file(platform, scene.id, spool(platform, shared_data / UTM_SAMPLE))
    assert (created1, created2) == (True, False)
    assert second.id == first.id
    assert len(platform.index.list_models(scene.id)) == 1
    # another scene gets its own model sharing the stored file
    other = scene_service.create_scene(platform, "other")
    third, created3 = _import(platform, shared_data / UTM_SAMPLE, other.id)
    assert created3 and third.id != first.id and third.source_key == first.source_key
    assert [k for k in _stored_keys(platform) if k.startswith("ifc/")] == [first.source_key]


def test_two_concurrent_imports_of_the_same_file_give_one_model(platform: Platform, viaduct_ifc: Path) -> None:
    scene = scene_service.create_scene(platform, "s")
    received = [spool(platform, viaduct_ifc) for _ in range(4)]
    barrier = threading.Barrier(len(received))
    results: list = []

    def run(r) -> None:
        barrier.wait()
        results.append(model_service.import_file(platform, scene.id, r))

    threads = [threading.Thread(target=run, args=(r,)) for r in received]
    for t in threads:
        t.start()
    for t in threads:
        t.join()
    assert sorted(created for _, created in results) == [False, False, False, True]
    assert len({m.id for m, _ in results}) == 1
    assert len(platform.index.list_models(scene.id)) == 1
    model = results[0][0]
    model = platform.index.get_model(model.id)
    platform.jobs.wait(model.job_id)
    assert len([k for k in _stored_keys(platform) if k.startswith("ifc/")]) == 1
    assert list(platform.tmp_dir.iterdir()) == []


def test_a_model_without_georeference_is_placed_by_a_later_explicit_one(platform: Platform, shared_data: Path) -> None:
    scene = scene_service.create_scene(platform, "s")
    model, _ = _import(platform, shared_data / HOUSE_SAMPLE, scene.id)
    assert model.status == "not_georeferenced"
    assert "latitude" in model.message and model.extent is None and model.georeference is None
    assert platform.index.models_near(40.0, 14.0, 100_000) == []
    updated, job = model_service.update_model(platform, model.id, georeference=model_service.explicit_georeference(
        40.85, 14.26, 20.0, 30.0))
    assert job is not None and updated.status in ("queued", "parsing")
    assert platform.jobs.wait(job.id).status == "done"
    model = platform.index.get_model(model.id)
    assert model.status == "ready"
    assert model.georeference["source"] == "metadata"
    assert (model.georeference["latitude_deg"], model.georeference["longitude_deg"]) == (40.85, 14.26)
    assert model.georeference["azimuth_deg"] == 30.0
    near = platform.index.models_near(40.85, 14.26, 200.0)
    assert [n.model.id for n in near] == [model.id]
    assert platform.graph.ask(
        f"ASK {{ GRAPH <{vocab.scene_iri(scene.id)}> {{ <{vocab.model_iri(model.id)}> <{vocab.GEO}hasBoundingBox> ?e }} }}"
    )


def test_an_explicit_georeference_at_import_wins_over_the_map_conversion(platform: Platform, shared_data: Path) -> None:
    scene = scene_service.create_scene(platform, "s")
    georef = model_service.explicit_georeference(40.86919, 14.25741, 35.0, 62.0)
    model, _ = _import(platform, shared_data / UTM_SAMPLE, scene.id, georeference=georef)
    assert model.georeference["source"] == "metadata"
    assert model.georeference["latitude_deg"] == 40.86919
    assert model.explicit_georeference == georef
    assert [n.model.id for n in platform.index.models_near(40.86919, 14.25741, 200)] == [model.id]
    assert platform.index.models_near(49.0955, 8.4337, 1000) == []


def test_a_model_with_no_geometry_is_kept_with_a_clear_message_and_no_extent(platform: Platform,
                                                                            shared_data: Path) -> None:
    scene = scene_service.create_scene(platform, "s")
    model, _ = _import(platform, shared_data / NO_GEOMETRY_SAMPLE, scene.id,
                       georeference=model_service.explicit_georeference(45.0, 9.0))
    assert model.status == "ready"
    assert "no element geometry" in model.message
    assert model.extent is None
    assert platform.index.models_near(45.0, 9.0, 1000) == []


@pytest.mark.parametrize(
    "make, error, words",
    [
        (lambda src: b"\x89PNG\r\n\x1a\n" + b"\0" * 100, InvalidUploadError, "not an IFC file"),
        (lambda src: src[: len(src) // 2], InvalidUploadError, "truncated"),
        (lambda src: src.replace(b"FILE_SCHEMA(('IFC4X3_ADD2'))", b"FILE_SCHEMA(('IFC9X9'))"), UnsupportedSchemaError,
         "unknown schema 'IFC9X9'"),
        (lambda src: b"", InvalidUploadError, "empty"),
    ],
    ids=["not-an-ifc", "truncated", "unknown-schema", "empty"],
)
def test_bad_files_are_refused_and_leave_nothing(any_platform: Platform, viaduct_ifc: Path, tmp_path: Path,
                                                 make, error, words) -> None:
    p = any_platform
    scene = scene_service.create_scene(p, "s")
    bad = tmp_path / "bad.ifc"
    source = viaduct_ifc.read_bytes()
    assert b"FILE_SCHEMA(('IFC4X3_ADD2'))" in source
    bad.write_bytes(make(source))
    with pytest.raises(error, match=words):
        model_service.import_file(p, scene.id, spool(p, bad))
    _nothing_of_models(p)


def test_a_draft_schema_is_refused_naming_it(platform: Platform, shared_data: Path) -> None:
    scene = scene_service.create_scene(platform, "s")
    with pytest.raises(UnsupportedSchemaError, match="IFC4X3_RC3"):
        model_service.import_file(platform, scene.id, spool(platform, shared_data / DRAFT_SAMPLE))
    _nothing_of_models(platform)


def test_latitude_91_is_refused_with_a_clear_message() -> None:
    with pytest.raises(InvalidGeoreferenceInputError, match=r"latitude must lie in \[-90, 90\] degrees, got 91"):
        model_service.explicit_georeference(91.0, 14.0)
    with pytest.raises(InvalidGeoreferenceInputError, match="both latitude and longitude"):
        model_service.explicit_georeference(40.0, None)
    with pytest.raises(InvalidGeoreferenceInputError, match="finite"):
        model_service.explicit_georeference(float("nan"), 14.0)


def test_a_job_that_crashes_midway_removes_its_partial_graph_and_lake_objects(
    any_platform: Platform, viaduct_ifc: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    p = any_platform
    scene = scene_service.create_scene(p, "s")
    reached = {}

    def crash(model_id, boxes):  # after the model graph and the boxes object were written
        reached["graph"] = vocab.model_iri(model_id) in p.graph.named_graphs()
        reached["boxes"] = p.lake.stat(model_service.boxes_key_for(model_id)) is not None
        raise RuntimeError("disk on fire")

    monkeypatch.setattr(p.index, "replace_element_boxes", crash)
    model, _ = model_service.import_file(p, scene.id, spool(p, viaduct_ifc))
    job = p.jobs.wait(model.job_id)
    assert reached == {"graph": True, "boxes": True}
    assert job.status == "failed"
    assert "internal error" in job.message and "disk on fire" not in job.message
    failed = p.index.get_model(model.id)
    assert failed.status == "failed" and failed.message == job.message
    assert vocab.model_iri(model.id) not in p.graph.named_graphs()
    assert p.lake.stat(model_service.boxes_key_for(model.id)) is None
    assert len(p.index.element_boxes(model.id)) == 0
    assert failed.extent is None and p.index.models_near(DEMO_LATITUDE_DEG, DEMO_LONGITUDE_DEG, 500) == []
    # the uploaded file stays with the failed model; uploading it again retries the parse
    assert _stored_keys(p) == [model.source_key]
    monkeypatch.undo()
    again, created = model_service.import_file(p, scene.id, spool(p, viaduct_ifc))
    assert (again.id, created) == (model.id, False)
    assert p.jobs.wait(again.job_id).status == "done"
    assert p.index.get_model(model.id).status == "ready"


def test_a_job_left_running_by_a_dead_process_is_cleaned_and_run_again(make_platform, embedded_graph, fs_lake,
                                                                       viaduct_ifc: Path) -> None:
    p = make_platform(embedded_graph, fs_lake, start_jobs=False)
    scene = scene_service.create_scene(p, "s")
    model, _ = model_service.import_file(p, scene.id, spool(p, viaduct_ifc))
    # what a process killed during "loading graph" leaves: the job running, a partial model graph
    job = p.index.claim_job("somehost-that-died:1:x", ("import-ifc",))
    p.graph.update(f"INSERT DATA {{ GRAPH <{vocab.model_iri(model.id)}> {{ <urn:x> <urn:partial> 1 }} }}")
    p.index.update_job(job.id, stage="loading graph", percent=80)
    p.index.read().execute("UPDATE jobs SET heartbeat = 0 WHERE id = ?", (job.id,))
    assert p.jobs.recover() == [job.id]
    assert vocab.model_iri(model.id) not in p.graph.named_graphs()
    assert p.index.get_job(job.id).status == "queued"
    p.jobs.start()
    assert p.jobs.wait(job.id).status == "done"
    assert p.index.get_model(model.id).status == "ready"
    assert not p.graph.ask(f"ASK {{ GRAPH <{vocab.model_iri(model.id)}> {{ <urn:x> ?p ?o }} }}")


def _everything_of(p: Platform, model) -> dict:
    return {
        "index": p.index.get_model(model.id, include_hidden=True) is not None,
        "boxes": len(p.index.element_boxes(model.id)) > 0,
        "graph": vocab.model_iri(model.id) in p.graph.named_graphs(),
        "catalogue": p.graph.ask(f"ASK {{ GRAPH ?g {{ <{vocab.model_iri(model.id)}> ?p ?o }} }}"),
        "ifc": p.lake.stat(model.source_key) is not None,
        "boxes_object": p.lake.stat(model_service.boxes_key_for(model.id)) is not None,
    }


def test_deleting_a_model_removes_graph_lake_objects_and_index_entries(any_platform: Platform, viaduct_ifc: Path) -> None:
    p = any_platform
    scene = scene_service.create_scene(p, "s")
    model, _ = _import(p, viaduct_ifc, scene.id)
    assert set(_everything_of(p, model).values()) == {True}
    model_service.delete_model(p, model.id)
    assert set(_everything_of(p, model).values()) == {False}
    assert _stored_keys(p) == []
    with pytest.raises(ModelNotFoundError):
        model_service.get_model(p, model.id)


def test_a_failure_before_the_commit_point_of_a_deletion_changes_nothing(
    platform: Platform, viaduct_ifc: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    p = platform
    scene = scene_service.create_scene(p, "s")
    model, _ = _import(p, viaduct_ifc, scene.id)

    def unreachable(*args, **kwargs):
        raise GraphStoreError("connection refused")

    monkeypatch.setattr(catalogue, "remove_model", unreachable)
    with pytest.raises(GraphStoreError):
        model_service.delete_model(p, model.id)
    assert set(_everything_of(p, model).values()) == {True}
    assert p.index.get_model(model.id).status == "ready"
    assert [n.model.id for n in p.index.models_near(DEMO_LATITUDE_DEG, DEMO_LONGITUDE_DEG, 200)] == [model.id]


def test_a_failure_after_the_commit_point_is_finished_by_a_retry_or_the_next_start(
    make_platform, embedded_graph, fs_lake, viaduct_ifc: Path, monkeypatch: pytest.MonkeyPatch, tmp_path: Path
) -> None:
    p = make_platform(embedded_graph, fs_lake)
    scene = scene_service.create_scene(p, "s")
    model, _ = _import(p, viaduct_ifc, scene.id)
    second, _ = _import(p, viaduct_ifc.parent / viaduct_ifc.name, scene_service.create_scene(p, "t").id)

    def lake_down(*args, **kwargs):
        raise LakeError("503 from the object store")

    for m in (model, second):
        monkeypatch.setattr(p.lake, "delete_prefix", lake_down)
        with pytest.raises(DeletionIncompleteError, match="repeat the request"):
            model_service.delete_model(p, m.id)
        monkeypatch.undo()
        # invisible meanwhile: not readable, not listed, not found nearby, not in the catalogue
        with pytest.raises(ModelNotFoundError):
            model_service.get_model(p, m.id)
        assert m.id not in [x.id for x in p.index.list_models()]
        assert not p.graph.ask(f"ASK {{ GRAPH ?g {{ <{vocab.model_iri(m.id)}> ?p ?o }} }}")
    assert p.index.models_near(DEMO_LATITUDE_DEG, DEMO_LONGITUDE_DEG, 500) == []
    # a retry finishes the first
    model_service.delete_model(p, model.id)
    assert p.index.get_model(model.id, include_hidden=True) is None
    # the next start finishes the second
    p.jobs.stop()
    assert model_service.resume_deletions(p) == 1
    assert set(_everything_of(p, second).values()) == {False}
    assert _stored_keys(p) == []


def test_uploading_a_file_whose_deletion_was_left_unfinished_finishes_it_and_imports_afresh(
    platform: Platform, viaduct_ifc: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    scene = scene_service.create_scene(platform, "s")
    old, _ = _import(platform, viaduct_ifc, scene.id)
    monkeypatch.setattr(platform.lake, "delete_prefix", lambda prefix: (_ for _ in ()).throw(LakeError("down")))
    with pytest.raises(DeletionIncompleteError):
        model_service.delete_model(platform, old.id)
    monkeypatch.undo()
    new, created = _import(platform, viaduct_ifc, scene.id)
    assert created and new.id != old.id and new.status == "ready"
    assert platform.index.get_model(old.id, include_hidden=True) is None
    assert vocab.model_iri(old.id) not in platform.graph.named_graphs()
    assert [m.id for m in platform.index.list_models(scene.id)] == [new.id]


def test_deleting_a_scene_deletes_its_models(platform: Platform, viaduct_ifc: Path, shared_data: Path) -> None:
    scene = scene_service.create_scene(platform, "s")
    a, _ = _import(platform, viaduct_ifc, scene.id)
    b, _ = _import(platform, shared_data / UTM_SAMPLE, scene.id)
    scene_service.delete_scene(platform, scene.id)
    assert platform.index.list_scenes() == []
    assert platform.index.list_models(include_hidden=True) == []
    assert platform.graph.named_graphs() == []
    assert _stored_keys(platform) == []
    for m in (a, b):
        assert set(_everything_of(platform, m).values()) == {False}


def test_the_index_is_rebuilt_from_the_graph_and_the_lake(any_platform: Platform, viaduct_ifc: Path,
                                                          shared_data: Path) -> None:
    from campata.services.rebuild import rebuild_index

    p = any_platform
    scene = scene_service.create_scene(p, "Volto Santo", "the viaduct")
    a, _ = _import(p, viaduct_ifc, scene.id)
    b, _ = _import(p, shared_data / HOUSE_SAMPLE, scene.id)
    before = {m.id: m for m in p.index.list_models()}
    boxes_before = p.index.element_boxes(a.id)
    p.index.clear_derived()
    assert p.index.list_models() == [] and p.index.models_near(DEMO_LATITUDE_DEG, DEMO_LONGITUDE_DEG, 200) == []
    report = rebuild_index(p)
    assert (report.scenes, report.models) == (1, 2)
    assert [s.name for s in p.index.list_scenes()] == ["Volto Santo"]
    after = {m.id: m for m in p.index.list_models()}
    assert set(after) == set(before)
    for mid, m in before.items():
        got = after[mid]
        for field in ("name", "filename", "sha256", "size_bytes", "source_key", "status", "message", "ifc_schema",
                      "element_count", "triple_count", "georeference", "extent", "boxes_key", "warnings",
                      "created_at"):
            assert getattr(got, field) == getattr(m, field), field
    boxes_after = p.index.element_boxes(a.id)
    assert boxes_after.global_ids == boxes_before.global_ids
    assert (boxes_after.min_xyz == boxes_before.min_xyz).all() and (boxes_after.max_xyz == boxes_before.max_xyz).all()
    assert [n.model.id for n in p.index.models_near(DEMO_LATITUDE_DEG, DEMO_LONGITUDE_DEG, 200)] == [a.id]


def test_a_separate_parser_process_runs_the_jobs_the_scenes_service_queues(
    remote_graph, s3_lake, viaduct_ifc: Path, tmp_path: Path, oxigraph_endpoint, minio_endpoint
) -> None:
    from campata.platform import open_platform
    from campata.stores.graph.remote import RemoteGraphStore
    from campata.stores.lake.s3 import S3Lake
    from tests.backend.services.helpers import settings_for

    data = tmp_path / "shared"
    scenes_side = open_platform(settings_for(data, services="scenes"), graph=remote_graph, lake=s3_lake)
    endpoint, access_key, secret_key = minio_endpoint
    parser_side = open_platform(
        settings_for(data, services="parser"), isolate_jobs=False,
        graph=RemoteGraphStore(*oxigraph_endpoint, timeout_s=30.0),
        lake=S3Lake(endpoint, access_key, secret_key, s3_lake.bucket, secure=False),
    )
    try:
        assert not scenes_side.jobs.running and parser_side.jobs.running
        scene = scene_service.create_scene(scenes_side, "s")
        model, _ = model_service.import_file(scenes_side, scene.id, spool(scenes_side, viaduct_ifc))
        job = scenes_side.jobs.wait(model.job_id, timeout_s=60)
        assert job.status == "done" and job.worker == parser_side.jobs.worker_id
        assert scenes_side.index.get_model(model.id).status == "ready"
        assert vocab.model_iri(model.id) in scenes_side.graph.named_graphs()
    finally:
        parser_side.close()
        scenes_side.jobs.stop()
        scenes_side.index.close()


def _house_with_notes(path: Path, shared_data: Path, notes_bytes: int) -> Path:
    """The house sample with a text property of ``notes_bytes`` characters on its first wall."""
    import ifcopenshell
    import ifcopenshell.api

    f = ifcopenshell.open(str(shared_data / HOUSE_SAMPLE))
    pset = ifcopenshell.api.run("pset.add_pset", f, product=f.by_type("IfcWall")[0], name="Pset_Inspection")
    ifcopenshell.api.run("pset.edit_pset", f, pset=pset, properties={"Notes": "n" * notes_bytes})
    f.write(str(path))
    return path


def test_a_value_larger_than_the_graph_store_reads_fails_the_job_saying_so(
    any_platform: Platform, shared_data: Path, tmp_path: Path
) -> None:
    """A 17 MiB text property: over the 16 MiB the graph store's parser reads as one statement.
    The job fails naming the value, its size and the limit (it used to fail as "internal error"
    when the store's bulk load ran out of buffer); nothing of the model stays in the graph."""
    p = any_platform
    scene = scene_service.create_scene(p, "s")
    big = _house_with_notes(tmp_path / "house-notes.ifc", shared_data, 17 * 1024 * 1024)
    model, _ = model_service.import_file(p, scene.id, spool(p, big))
    job = p.jobs.wait(model.job_id, timeout_s=300)
    assert job.status == "failed"
    assert "a value of 17.0 MiB" in job.message and "larger than the 16 MiB the graph store reads" in job.message
    assert ":Notes>" in job.message, job.message  # the property's node
    assert "internal error" not in job.message
    assert p.index.get_model(model.id).message == job.message
    assert vocab.model_iri(model.id) not in p.graph.named_graphs()


def test_a_value_just_under_the_graph_store_limit_is_stored_whole(
    any_platform: Platform, shared_data: Path, tmp_path: Path
) -> None:
    p = any_platform
    scene = scene_service.create_scene(p, "s")
    size = 16 * 1024 * 1024 - 4096
    model, _ = _import(p, _house_with_notes(tmp_path / "house-notes.ifc", shared_data, size), scene.id)
    assert p.jobs.wait(model.job_id, timeout_s=300).status == "done"
    rows = p.graph.select(f"SELECT (STRLEN(?v) AS ?n) WHERE {{ GRAPH <{vocab.model_iri(model.id)}> {{ ?s ?p ?v"
                          f" FILTER(isLiteral(?v) && STRLEN(?v) > 1000000) }} }}")
    assert rows and {int(r["n"]) for r in rows} == {size}  # the value at each property level
