"""Models use cases: import an IFC file into a scene, read, re-georeference, download, delete, search
nearby. The routes (:mod:`campata.api.routes.models`, ``.scenes``) and the CLI (``campata
import-ifc``, ``campata demo``) share these functions.

Where things live: the IFC file in the lake under its SHA-256 (``ifc/<sha256>.ifc``, shared by the
models of several scenes that hold the same file); the model's graph in its named graph; its
catalogue entry in its scene's graph (:mod:`campata.services.catalogue`); the derived copy in the
index; element boxes in the index and in the lake (``models/<id>/element-boxes.json.gz``).

Guarantees:

- an upload that fails its checks (not an IFC, truncated, unknown schema, over the size limit)
  stores nothing; the same file uploaded twice to a scene, even concurrently, gives one model;
- parsing runs as an ``import-ifc`` job; a job that fails or crashes removes its partial graph,
  boxes and lake objects, and leaves the model ``failed`` with the reason (the uploaded file is
  kept so the model can be downloaded, re-georeferenced or deleted);
- deletion is all-or-nothing from the caller's view: every step before the commit point (removing
  the catalogue entry from the scene graph, one atomic update) is undone on failure; the steps after
  it are idempotent and are finished by a retry of the DELETE or at the next start, the model being
  invisible in the meantime.
"""

from __future__ import annotations

import dataclasses
import logging
import math
import os
import re
import shutil
import tempfile
import threading
import uuid
from collections.abc import Iterator
from pathlib import Path
from typing import TYPE_CHECKING, Any, BinaryIO

from campata import vocab
from campata.index import Extent, JobRecord, ModelBrief, ModelRecord, NearbyModel, utc_now
from campata.index.boxes import encode_boxes
from campata.jobs.runner import JobCancelledError, JobFailedError, Progress
from campata.owners import file_tag
from campata.services import catalogue
from campata.services.errors import (
    DeletionIncompleteError,
    InvalidGeoreferenceInputError,
    ModelBusyError,
    ModelNotFoundError,
    SceneNotFoundError,
)
from campata.services.uploads import ReceivedFile, check_ifc_file
from campata.stores.graph.base import RdfFormat

if TYPE_CHECKING:
    from campata.platform import Platform

log = logging.getLogger(__name__)

IMPORT_JOB = "import-ifc"
BUSY_STATUSES = ("queued", "parsing")
IFC_MEDIA_TYPE = "application/x-step"

_source_lock = threading.Lock()
"""Serialises "is the shared IFC file still referenced? then delete it" against "is it stored
already? then skip the upload" within this process."""


def source_key_for(sha256: str) -> str:
    """Lake key of an IFC file, content-addressed.

    >>> source_key_for("ab" * 32)
    'ifc/ab/abababababababababababababababababababababababababababababababab.ifc'
    """
    return f"ifc/{sha256[:2]}/{sha256}.ifc"


def boxes_key_for(model_id: str) -> str:
    return f"models/{model_id}/element-boxes.json.gz"


def model_prefix(model_id: str) -> str:
    return f"models/{model_id}/"


def new_id() -> str:
    return uuid.uuid4().hex


# ---- georeference input -----------------------------------------------------------------------

def explicit_georeference(
    latitude_deg: float | None, longitude_deg: float | None, altitude_m: float | None = None,
    azimuth_deg: float | None = None, scale: float | None = None,
) -> dict[str, Any] | None:
    """Validate explicit georeference fields (upload form, PATCH, CLI) into the stored form.

    Latitude and longitude come together or not at all; altitude and azimuth default to 0.

    >>> explicit_georeference(None, None) is None
    True
    >>> explicit_georeference(40.86919, 14.25741, 12.0, 370.0)["azimuth_deg"]
    10.0
    >>> explicit_georeference(91.0, 14.0)
    Traceback (most recent call last):
    ...
    campata.services.errors.InvalidGeoreferenceInputError: latitude must lie in [-90, 90] degrees, got 91.0
    """
    if latitude_deg is None and longitude_deg is None:
        if altitude_m is not None or azimuth_deg is not None:
            raise InvalidGeoreferenceInputError("altitude and azimuth need latitude and longitude as well")
        return None
    if latitude_deg is None or longitude_deg is None:
        raise InvalidGeoreferenceInputError("give both latitude and longitude, or neither")
    from campata.ifc.errors import GeoreferenceError
    from campata.ifc.georef import Georeference

    checks = (("latitude", latitude_deg, -90.0, 90.0), ("longitude", longitude_deg, -180.0, 180.0))
    for name, value, lo, hi in checks:
        if not isinstance(value, (int, float)) or not math.isfinite(value):
            raise InvalidGeoreferenceInputError(f"{name} must be a finite number of degrees, got {value!r}")
        if not lo <= value <= hi:
            raise InvalidGeoreferenceInputError(f"{name} must lie in [{lo:g}, {hi:g}] degrees, got {value!r}")
    try:
        g = Georeference(
            latitude_deg=float(latitude_deg), longitude_deg=float(longitude_deg),
            altitude_m=float(altitude_m if altitude_m is not None else 0.0),
            azimuth_deg=float(azimuth_deg if azimuth_deg is not None else 0.0),
            scale=float(scale if scale is not None else 1.0), source="metadata",
        )
    except GeoreferenceError as e:
        raise InvalidGeoreferenceInputError(str(e)) from None
    return georef_to_dict(g)


def georef_to_dict(g: Any) -> dict[str, Any]:
    d = {"latitude_deg": g.latitude_deg, "longitude_deg": g.longitude_deg, "altitude_m": g.altitude_m,
         "azimuth_deg": g.azimuth_deg, "scale": g.scale, "source": g.source, "crs": g.crs}
    details = getattr(g, "details", None) or {}
    if details:
        d["details"] = _jsonable(details)
    return d


def _jsonable(value: Any) -> Any:
    if isinstance(value, dict):
        return {str(k): _jsonable(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [_jsonable(v) for v in value]
    if isinstance(value, (str, int, bool)) or value is None:
        return value
    if isinstance(value, float):
        return value if math.isfinite(value) else None
    try:
        return float(value)
    except (TypeError, ValueError):
        return str(value)


# ---- reading ----------------------------------------------------------------------------------

def get_model(platform: Platform, model_id: str) -> ModelRecord:
    model = platform.index.get_model(model_id)
    if model is None:
        raise ModelNotFoundError(model_id)
    return model


def list_models(platform: Platform, scene_id: str) -> list[ModelRecord]:
    if platform.index.get_scene(scene_id) is None:
        raise SceneNotFoundError(scene_id)
    return platform.index.list_models(scene_id)


def nearby_models(platform: Platform, lat_deg: float, lon_deg: float, radius_m: float = 200.0,
                  limit: int | None = None, scene_ids: set[str] | None = None) -> list[NearbyModel]:
    """Models whose extent lies within ``radius_m`` of the point, nearest first (the R*Tree); only
    those of ``scene_ids`` when given (the scenes a caller may read)."""
    if scene_ids is None:
        return platform.index.models_near(lat_deg, lon_deg, radius_m, limit=limit)
    found = [n for n in platform.index.models_near(lat_deg, lon_deg, radius_m) if n.model.scene_id in scene_ids]
    return found[:limit] if limit is not None else found


_plans: dict[tuple[int, str, str], list[tuple[float, float]] | None] = {}
_plans_lock = threading.Lock()


def model_footprints(platform: Platform, models: list[ModelRecord] | list[ModelBrief],
                     ) -> dict[str, list[tuple[float, float]] | None]:
    """Each model's outline in its own frame: the rectangle (x, y metres, counter-clockwise from
    the min corner) around its element boxes, None for a model without any. The client turns it
    into a map footprint through a georeference, a candidate one included (the live preview of a
    correction). Computed once per model version (the models' ``updated_at``), then cached."""
    keys = {m.id: (id(platform.index), m.id, str(m.updated_at)) for m in models}
    with _plans_lock:
        known = {mid: _plans[k] for mid, k in keys.items() if k in _plans}
    missing = [mid for mid in keys if mid not in known]
    if missing:
        boxes = platform.index.model_plan_boxes(missing)
        fresh = {}
        for mid in missing:
            b = boxes.get(mid)
            fresh[mid] = None if b is None else [(b[0], b[1]), (b[2], b[1]), (b[2], b[3]), (b[0], b[3])]
        with _plans_lock:
            if len(_plans) > 100_000:
                _plans.clear()
            for mid, plan in fresh.items():
                _plans[keys[mid]] = plan
        known.update(fresh)
    return known


def open_source(platform: Platform, model_id: str) -> tuple[ModelRecord, BinaryIO, int]:
    """The model and a stream of its IFC file (caller closes it), with its size in bytes."""
    model = get_model(platform, model_id)
    stream = platform.lake.open(model.source_key)
    return model, stream, model.size_bytes


def iter_stream(stream: BinaryIO, chunk_bytes: int = 1024 * 1024) -> Iterator[bytes]:
    try:
        while chunk := stream.read(chunk_bytes):
            yield chunk
    finally:
        stream.close()


# ---- importing --------------------------------------------------------------------------------

def _write_catalogue(platform: Platform, model: ModelRecord) -> None:
    catalogue.write_model(platform.graph, model, platform.lake.url(model.source_key))


def import_file(
    platform: Platform, scene_id: str, received: ReceivedFile, *, name: str | None = None,
    georeference: dict[str, Any] | None = None,
) -> tuple[ModelRecord, bool]:
    """Import a spooled IFC file into a scene and queue its parsing; returns (model, created).

    ``created`` is False when the scene already holds the same file (same SHA-256): the existing
    model is returned (a failed one is queued for parsing again; given a ``georeference`` other
    than its explicit one, the model takes it and is processed again, as by
    :func:`update_model`). The spooled file is always removed. All-or-nothing: on any error nothing of the new model remains.
    """
    try:
        if platform.index.get_scene(scene_id) is None:
            raise SceneNotFoundError(scene_id)
        check_ifc_file(received.path)
        now = utc_now()
        filename = _safe_filename(received.filename)
        model = ModelRecord(
            id=new_id(), scene_id=scene_id, name=(name or Path(filename).stem or "model").strip()[:200],
            filename=filename, sha256=received.sha256, size_bytes=received.size_bytes,
            source_key=source_key_for(received.sha256), status="queued", created_at=now, updated_at=now,
            explicit_georeference=georeference,
        )
        existing = platform.index.claim_model(model)
        if existing is not None and existing.status == "deleting":
            # an unfinished deletion of the same file: finish it, then import afresh
            delete_model(platform, existing.id)
            existing = platform.index.claim_model(model)
        if existing is not None:
            if georeference is not None and georeference != existing.explicit_georeference:
                # The same file again, with a georeference: it applies to the model the scene holds
                # (as a PATCH would: re-processed as a job); 409 while that model is busy.
                updated, _ = update_model(platform, existing.id, georeference=georeference)
                return updated, False
            if existing.status == "failed":
                return _requeue(platform, existing), False
            return existing, False
        created_object = False
        try:
            with _source_lock:  # against a deletion dropping the shared file meanwhile
                if platform.lake.stat(model.source_key) is None:
                    with open(received.path, "rb") as f:
                        platform.lake.put(model.source_key, f, IFC_MEDIA_TYPE)
                    created_object = True
            _write_catalogue(platform, model)
            job = platform.jobs.submit(IMPORT_JOB, model_id=model.id, payload={"reason": "upload"})
            model = platform.index.update_model(model.id, job_id=job.id)
        except BaseException:
            _undo_import(platform, model, created_object)
            raise
        return model, True
    finally:
        received.discard()


def _undo_import(platform: Platform, model: ModelRecord, created_object: bool) -> None:
    """Compensate a half-done import (best effort; every step is idempotent)."""

    def drop_stored_file() -> None:
        with _source_lock:
            if created_object and platform.index.source_key_references(model.source_key) == 0:
                platform.lake.delete(model.source_key)

    steps = (
        lambda: catalogue.remove_model(platform.graph, model.scene_id, model.id),
        lambda: platform.index.delete_model(model.id),
        drop_stored_file,
    )
    for step in steps:
        try:
            step()
        except Exception:
            log.exception("could not undo part of the import of model %s", model.id)


def _requeue(platform: Platform, model: ModelRecord) -> ModelRecord:
    # the model row first, then the job: a worker that claims the job at once sees the new state
    model = platform.index.update_model(model.id, status="queued", message=None)
    _write_catalogue(platform, model)
    job = platform.jobs.submit(IMPORT_JOB, model_id=model.id, payload={"reason": "retry"})
    return platform.index.update_model(model.id, job_id=job.id)


def _safe_filename(filename: str) -> str:
    """The last path segment of a client-supplied name, without control characters.

    >>> _safe_filename("C:\\\\models\\\\viadotto ü.ifc")
    'viadotto ü.ifc'
    """
    base = re.split(r"[\\\\/]", filename or "")[-1]
    base = "".join(c for c in base if c.isprintable() and c not in '"').strip()
    return base[:255] or "model.ifc"


def update_model(platform: Platform, model_id: str, *, name: str | None = None,
                 georeference: dict[str, Any] | None = None) -> tuple[ModelRecord, JobRecord | None]:
    """Rename a model and/or give it an explicit georeference. A new georeference re-runs the
    conversion as a job (footprints, extent and index depend on it)."""
    model = get_model(platform, model_id)
    if georeference is not None and model.status in BUSY_STATUSES:
        raise ModelBusyError(f"model {model_id!r} is being processed ({model.status}); wait for job {model.job_id}")
    changes: dict[str, Any] = {}
    if name is not None:
        changes["name"] = name.strip()
    if georeference is not None:
        changes.update(explicit_georeference=georeference, status="queued", message=None)
    if not changes:
        return model, None
    # the model row and its catalogue entry first, then the job: a worker that claims the job at
    # once must see the new georeference
    updated = platform.index.update_model(model.id, **changes)
    try:
        _write_catalogue(platform, updated)
    except BaseException:
        platform.index.update_model(model.id, **{k: getattr(model, k) for k in changes})
        raise
    job = None
    if georeference is not None:
        job = platform.jobs.submit(IMPORT_JOB, model_id=model.id, payload={"reason": "georeference"})
        updated = platform.index.update_model(model.id, job_id=job.id)
    return updated, job


# ---- the parsing job --------------------------------------------------------------------------

_STAGE_SPANS = {
    "opening": (2.0, 5.0), "structure": (5.0, 15.0), "properties": (15.0, 35.0),
    "geometry": (35.0, 75.0), "writing": (75.0, 80.0),
}


class ImportIfcJob:
    """The ``import-ifc`` job: IFC file -> model graph, element boxes, extent, catalogue."""

    def __init__(self, platform: Platform):
        self.platform = platform

    def run(self, job: JobRecord, progress: Progress) -> str | None:
        p = self.platform
        model = p.index.get_model(job.model_id or "", include_hidden=True)
        if model is None or model.status == "deleting":
            return "the model was deleted before it was parsed"
        model = p.index.update_model(model.id, status="parsing", message=None)
        _write_catalogue(p, model)
        # tagged with this process (campata.owners): a later start-up removes it if we die
        tmp = Path(tempfile.mkdtemp(prefix=f"job-{job.id[:8]}-p{file_tag()}-", dir=p.tmp_dir))
        try:
            return self._convert_and_load(job, model, tmp, progress)
        except (JobCancelledError, JobFailedError):
            raise
        except Exception as e:
            from campata.ifc.errors import IfcError
            from campata.jobs.isolation import ChildCrashedError

            if isinstance(e, (IfcError, ChildCrashedError)):
                message = _public(_crash_message(e) if isinstance(e, ChildCrashedError) else str(e), tmp)
                self.cleanup(job)
                self.on_failed(job, message)
                raise JobFailedError(message) from None
            raise
        finally:
            shutil.rmtree(tmp, ignore_errors=True)

    def _convert_and_load(self, job: JobRecord, model: ModelRecord, tmp: Path, progress: Progress) -> str:
        p = self.platform
        progress("fetching", 0.0)
        source = tmp / _local_name(model.filename)
        with p.lake.open(model.source_key) as src, open(source, "wb") as dst:
            shutil.copyfileobj(src, dst, 1024 * 1024)
        progress("fetching", 2.0)

        def on_progress(stage: str, fraction: float) -> None:
            lo, hi = _STAGE_SPANS.get(stage, (2.0, 80.0))
            progress(f"converting: {stage}", lo + (hi - lo) * max(0.0, min(1.0, float(fraction))))

        from campata.ifc.georef import georef_from_dict

        override = georef_from_dict(model.explicit_georeference) if model.explicit_georeference else None
        kwargs = {"ifc_path": source, "model_id": model.id, "georef_override": override, "out_dir": tmp / "out"}
        if p.isolate_jobs:
            from campata.jobs.isolation import call_in_child

            conversion = call_in_child("campata.ifc2rdf.convert", kwargs, progress=on_progress,
                                       cancel=_CancelView(progress))
        else:
            from campata.ifc2rdf import convert

            conversion = convert(progress=on_progress, **kwargs)

        progress("loading graph", 80.0)
        p.graph.replace_graph(vocab.model_iri(model.id), conversion.ntriples_path, RdfFormat.NTRIPLES)
        progress("indexing", 92.0)
        boxes_key = boxes_key_for(model.id)
        p.lake.put_bytes(boxes_key, encode_boxes(conversion.element_boxes), "application/gzip")
        p.index.replace_element_boxes(model.id, conversion.element_boxes)
        progress("cataloguing", 97.0)
        georef = georef_to_dict(conversion.georef) if conversion.georef is not None else None
        extent = Extent(*conversion.extent_wgs84) if conversion.extent_wgs84 else None
        warnings = list(conversion.warnings)
        if georef is None:
            status = "not_georeferenced"
            message = ("the model is not georeferenced: give its latitude, longitude, altitude and azimuth "
                       f"(PATCH /api/models/{model.id}) to place it")
        else:
            status = "ready"
            message = None
            if not conversion.element_boxes:
                message = "the model has no element geometry: it has no extent and is not found by nearby searches"
        if not conversion.element_boxes and georef is None:
            message = "the model has no element geometry and no georeference"
        current = p.index.get_model(model.id, include_hidden=True)
        if current is None or current.status == "deleting":
            self.cleanup(job)
            return "the model was deleted while it was parsed"
        updated = dataclasses.replace(
            current, status=status, message=message, ifc_schema=conversion.schema,
            element_count=conversion.element_count, triple_count=conversion.triple_count,
            georeference=georef, extent=extent, boxes_key=boxes_key, warnings=warnings, job_id=job.id,
            updated_at=utc_now(),
        )
        _write_catalogue(p, updated)
        p.index.put_model(updated)
        return f"{conversion.element_count} elements, {conversion.triple_count} triples"

    def cleanup(self, job: JobRecord) -> None:
        """Remove the partial results of an interrupted run: model graph, boxes (index and lake)."""
        p = self.platform
        if not job.model_id:
            return
        p.graph.drop_graph(vocab.model_iri(job.model_id))
        p.lake.delete(boxes_key_for(job.model_id))
        p.index.delete_element_boxes(job.model_id)
        model = p.index.get_model(job.model_id, include_hidden=True)
        if model is not None and model.status != "deleting":
            cleared = p.index.update_model(
                model.id, status="queued", extent=None, boxes_key=None, element_count=None, triple_count=None,
                georeference=None,
            )
            try:
                _write_catalogue(p, cleared)
            except Exception:
                log.exception("could not update the catalogue entry of model %s", model.id)

    def on_failed(self, job: JobRecord, message: str) -> None:
        """Mark the model failed with the reason (after :meth:`cleanup`)."""
        p = self.platform
        model = p.index.get_model(job.model_id or "", include_hidden=True)
        if model is None or model.status == "deleting":
            return
        failed = p.index.update_model(model.id, status="failed", message=message)
        _write_catalogue(p, failed)


class _CancelView:
    """An Event-like view of a Progress's cancellation, for call_in_child."""

    def __init__(self, progress: Progress):
        self._progress = progress

    def is_set(self) -> bool:
        return self._progress.cancelled


def _local_name(filename: str) -> str:
    stem = "".join(c if c.isalnum() or c in "-_." else "_" for c in filename)[:120]
    return stem if stem.lower().endswith(".ifc") else f"{stem or 'model'}.ifc"


def _crash_message(error) -> str:
    """A converter child that died (:class:`campata.jobs.isolation.ChildCrashedError`), for the
    person who uploaded the file."""
    from campata.jobs.isolation import crash_description

    how = crash_description(error.exit_code)
    during = f" in its {error.stage!r} stage" if error.stage else ""
    return (f"the IFC converter crashed on this file{during} ({how}); the model was not imported."
            " The file is probably malformed (for example a placement or a shape that refers to itself):"
            " check it with an IFC validator and upload it again")


def _public(message: str, tmp: Path) -> str:
    """A converter message fit for the caller: no temporary paths."""
    return message.replace(str(tmp) + os.sep, "").replace(str(tmp), "")


def register_jobs(platform: Platform) -> None:
    platform.jobs.register(IMPORT_JOB, ImportIfcJob(platform))


# ---- deleting ---------------------------------------------------------------------------------



def delete_model(platform: Platform, model_id: str) -> None:
    """Delete a model: catalogue entry, model graph and georeference revisions, lake objects, index entries.

    Order (see the module docstring): 1. index status ``deleting`` (hides it; undone on failure),
    2. commit point: remove the catalogue entry from the scene graph (undone: status restored),
    3. idempotent clean-up: drop the model graph and its revisions graph, delete its lake objects (the IFC file only when no
    other model shares it), delete its index rows. A failure in 3 raises DeletionIncompleteError;
    repeating the call (or the next start) finishes it.
    """
    p = platform
    model = p.index.get_model(model_id, include_hidden=True)
    if model is None:
        raise ModelNotFoundError(model_id)
    if model.status in BUSY_STATUSES:
        job = p.index.get_job(model.job_id) if model.job_id else None
        if job is not None and not job.finished:
            raise ModelBusyError(
                f"model {model_id!r} is being processed ({model.status}); delete it when job {job.id} has finished"
            )
    if model.status != "deleting":
        previous = model.status
        p.index.update_model(model_id, status="deleting")
        try:
            catalogue.remove_model(p.graph, model.scene_id, model_id)
        except BaseException:
            p.index.update_model(model_id, status=previous)
            raise
    else:
        catalogue.remove_model(p.graph, model.scene_id, model_id)
    try:
        _finish_deletion(p, model)
    except Exception as e:
        log.warning("deletion of model %s incomplete: %s", model_id, e)
        raise DeletionIncompleteError(
            f"model {model_id!r} was removed from its scene but some of its stored data could not be removed "
            "yet; repeat the request to finish"
        ) from e


def _finish_deletion(p: Platform, model: ModelRecord) -> None:
    p.graph.drop_graph(vocab.model_iri(model.id))
    p.graph.drop_graph(vocab.model_georeference_iri(model.id))
    p.lake.delete_prefix(model_prefix(model.id))
    with _source_lock:
        if p.index.source_key_references(model.source_key, excluding=model.id) == 0:
            p.lake.delete(model.source_key)
        p.index.delete_model(model.id)


def resume_deletions(platform: Platform) -> int:
    """Finish the deletions a previous process left incomplete; returns how many were finished."""
    done = 0
    for model in platform.index.models_with_status("deleting"):
        try:
            catalogue.remove_model(platform.graph, model.scene_id, model.id)
            _finish_deletion(platform, model)
            done += 1
        except Exception:
            log.exception("could not finish deleting model %s", model.id)
    return done
