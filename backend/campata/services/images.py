"""The images use cases: ingest a photo (validate, read its pose, place it, link it to elements,
store it all-or-nothing) and query the registered photos.

Ingest order, and what a failure at each step leaves behind (nothing):

1. validate the JPEG (limits checked from the headers, then a full decode into the web copy and the
   thumbnail): a rejection stores nothing;
2. hash the bytes; an image already stored under that SHA-256 is returned as it is. Concurrent
   uploads of the same bytes serialise on a claim in the index: the second waits and returns the
   record the first wrote;
3. read the metadata and the pose; choose the scene (given, or the scene of the nearest model
   within S_max = 200 m); a photo for which no scene can be chosen (no scene given, and no position or
   no model within S_max) goes to the platform-wide inbox as "unregistered", never dropped. Compute
   the placement and the element links for every georeferenced model of the scene within S_max;
4. record the intent (the claim: this process writes these bytes to that graph), write the three
   lake objects (content-addressed keys, in parallel), then the graph (one INSERT DATA), then the
   index rows with the intent's release (one transaction): the photo is acknowledged only then. A
   failure removes what the earlier steps wrote (lake objects that cannot be removed because the
   lake is down are remembered and removed by a later ingest) and the error goes up: store failures
   become a retryable 503. A crash (SIGKILL, power) at any point leaves the intent open; the next
   start-up, or the next ingest of the same bytes, rolls it back (:mod:`campata.services.image_recovery`).

:func:`move_image` puts a stored photo into another scene (or back into the inbox): placement and
element links are computed again for the new scene's models, then the graph (one update replacing
the photo's triples) and the index (one transaction) change; an index failure restores the graph.
"""

from __future__ import annotations

import hashlib
import logging
import math
import threading
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass, fields, replace
from datetime import UTC, datetime
from typing import TYPE_CHECKING, Literal
from urllib.parse import unquote

import numpy as np

from campata import vocab
from campata.images.linking import DEFAULT_MAX_RANGE_M, element_groups, link_elements
from campata.images.placement import DEFAULT_QUAD_DISTANCE_M, PlacementError, model_to_camera, placement
from campata.images.pose import CameraPose, ImageMetadata, Intrinsics
from campata.images.reader import read_metadata
from campata.images.validate import make_renditions, open_jpeg
from campata.index import utc_now
from campata.index.images import Depicted, ImageRecord, ImageStore
from campata.services import image_graph, image_recovery
from campata.services.errors import NotFoundError, PlatformError, SceneNotFoundError
from campata.stores.lake.base import LakeError
from campata.terms import string as string_literal

if TYPE_CHECKING:
    from campata.index import ModelRecord
    from campata.platform import Platform

log = logging.getLogger(__name__)

S_MAX_M = 200.0
"""Proximity radius for choosing the scene and the models a photo is placed against (paper: S_max)."""


class ImageNotFoundError(NotFoundError):
    def __init__(self, sha256: str):
        super().__init__(f"no image with id {sha256!r}")


@dataclass(frozen=True)
class IngestOutcome:
    record: ImageRecord
    created: bool


def lake_keys(sha256: str) -> dict[str, str]:
    base = f"images/{sha256[:2]}/{sha256}"
    return {"original": f"{base}/original.jpg", "web": f"{base}/web.jpg", "thumbnail": f"{base}/thumb.jpg"}


_LAKE_POOL = ThreadPoolExecutor(max_workers=6, thread_name_prefix="image-lake")
"""Writes the objects of an ingest in parallel (shared by all ingests of the process)."""

_stores: dict[int, ImageStore] = {}
_stores_lock = threading.Lock()


def image_store(platform: Platform) -> ImageStore:
    """The images' tables of this platform's index (created on first use)."""
    key = id(platform.index)
    with _stores_lock:
        store = _stores.get(key)
        if store is None or store.index is not platform.index:
            store = ImageStore(platform.index)
            _stores[key] = store
        return store


# ---- element boxes, cached per model version ----------------------------------------------------
_boxes_cache: dict[tuple[int, str, str], object] = {}
_boxes_lock = threading.Lock()


def _model_boxes(platform: Platform, model: ModelRecord):
    key = (id(platform.index), model.id, str(model.updated_at))
    with _boxes_lock:
        hit = _boxes_cache.get(key)
    if hit is None:
        hit = platform.index.element_boxes(model.id)
        with _boxes_lock:
            for k in [k for k in _boxes_cache if k[:2] == key[:2]]:
                del _boxes_cache[k]
            _boxes_cache[key] = hit
    return hit


_groups_cache: dict[tuple[int, str, str], np.ndarray] = {}


def _model_groups(platform: Platform, model: ModelRecord, boxes) -> np.ndarray:
    """Which of a model's boxes are assemblies (:func:`element_groups`), once per model version."""
    key = (id(platform.index), model.id, str(model.updated_at))
    with _boxes_lock:
        hit = _groups_cache.get(key)
    if hit is None:
        hit = element_groups(boxes.min_xyz, boxes.max_xyz)
        with _boxes_lock:
            for k in [k for k in _groups_cache if k[:2] == key[:2]]:
                del _groups_cache[k]
            _groups_cache[key] = hit
    return hit


def _georef(model: ModelRecord):
    from campata.ifc.georef import georef_from_dict

    return None if not model.georeference else georef_from_dict(model.georeference)


def _nearby(platform: Platform, pose: CameraPose) -> list:
    """Models within S_max of the camera, nearest first (:meth:`campata.index.Index.models_near`)."""
    return platform.index.models_near(pose.latitude_deg, pose.longitude_deg, S_MAX_M)


def _placed_models(
    platform: Platform, scene_id: str, pose: CameraPose, nearby: list | None = None
) -> list[tuple[ModelRecord, object]]:
    """Georeferenced models of the scene within S_max of the camera, nearest first."""
    out = []
    for near in _nearby(platform, pose) if nearby is None else nearby:
        model = near.model
        if model.scene_id != scene_id or model.status != "ready":
            continue
        georef = _georef(model)
        if georef is not None:
            out.append((model, georef))
    return out


NO_SCENE_NEARBY = (f"no model lies within {S_MAX_M:g} m of the photo's position and no scene was given: "
                   "the photo waits in the inbox")
"""Why a photo with a position is in the inbox (a photo without one keeps the reader's reason)."""


def _existing_scene(platform: Platform, scene_id: str) -> str:
    """The id of a scene that exists (the index answers; the scenes' use cases are a layer above)."""
    if platform.index.get_scene(scene_id) is None:
        raise SceneNotFoundError(scene_id)
    return scene_id


def _choose_scene(platform: Platform, scene_id: str | None, nearby: list | None,
                  choosable: set[str] | None = None) -> str | None:
    """The given scene (which must exist), else the scene of the nearest model within S_max
    (``nearby``: :func:`_nearby`, None without a position) among the ``choosable`` scenes (those
    the uploader may add photos to; None: any), else None: the inbox."""
    if scene_id is not None:
        return _existing_scene(platform, scene_id)
    candidates = [n for n in nearby or () if choosable is None or n.model.scene_id in choosable]
    return candidates[0].model.scene_id if candidates else None


MOVED_TO_INBOX = "moved to the inbox: the photo is in no scene"


def _status(
    scene_id: str | None, pose: CameraPose | None, pose_problem: str | None, inbox_reason: str = NO_SCENE_NEARBY
) -> tuple[str, str | None]:
    """(status, problem): registered when the photo has a position and a scene."""
    if pose is None:
        return "unregistered", pose_problem or "no position in the metadata"
    if scene_id is None:
        return "unregistered", inbox_reason
    return "registered", None


def _place(
    platform: Platform, scene_id: str | None, pose: CameraPose | None, intrinsics: Intrinsics,
    nearby: list | None = None,
) -> tuple[dict | None, list[Depicted]]:
    """The placement (None without an orientation) and the element links of a photo in a scene."""
    if pose is None or pose.q_cameraToEnu is None:
        return None, []
    models = _placed_models(platform, scene_id, pose, nearby) if scene_id is not None else []
    try:
        placed = placement(pose, intrinsics, [(m.id, g) for m, g in models], DEFAULT_QUAD_DISTANCE_M)
    except PlacementError:
        placed = None
    return placed, link_photo(platform, pose, intrinsics, models)


def _iso(dt: datetime | None) -> tuple[str | None, float | None]:
    """(ISO 8601 text, seconds since 1970): a local time whose zone is unknown keeps no zone and has
    no epoch (it is no instant), so it is never counted as UTC in time filters, order or statistics."""
    if dt is None:
        return None, None
    if dt.tzinfo is None:
        return dt.isoformat(timespec="milliseconds"), None
    utc = dt.astimezone(UTC)
    return utc.isoformat(timespec="milliseconds").replace("+00:00", "Z"), utc.timestamp()


GROUND_Z_M = 0.0
BURIED_BELOW_M = 0.05
"""An element whose box top lies more than this below the model's ground (z = 0 of the model
frame, the convention of the client's ``bim/`` loader when a model has no terrain) is buried: a
camera above the ground cannot see it (piles, pile caps), so it is not linked to the photo."""


def link_photo(
    platform: Platform,
    pose: CameraPose,
    intrinsics: Intrinsics,
    models: list[tuple[ModelRecord, object]],
    max_range_m: float = DEFAULT_MAX_RANGE_M,
) -> list[Depicted]:
    """Elements of the given models the photo shows, best first. From a camera above the model's
    ground, elements buried below it are not linked (:data:`BURIED_BELOW_M`)."""
    out: list[Depicted] = []
    for model, georef in models:
        boxes = _model_boxes(platform, model)
        if len(boxes) == 0:
            continue
        a, b, camera = model_to_camera(pose, georef)
        rows = np.arange(len(boxes))
        if camera.p_cameraInF[2] > GROUND_Z_M:
            rows = rows[boxes.max_xyz[:, 2] >= GROUND_Z_M - BURIED_BELOW_M]
        groups = _model_groups(platform, model, boxes)[rows]  # assemblies, whatever is left out
        for link in link_elements(boxes.min_xyz[rows], boxes.max_xyz[rows], a, b, intrinsics,
                                  max_range_m=max_range_m, groups=groups):
            i = int(rows[link.index])
            out.append(Depicted(model.id, boxes.global_ids[i], boxes.ifc_classes[i], boxes.names[i],
                                link.score, link.coverage, link.visibility, link.distance_m))
    out.sort(key=lambda d: (-d.score, d.distance_m))
    return out


SCENE_RADIUS_M = 2000.0
"""Default for how far a photo given for a scene may lie from every model of that scene (the bulk
import's ``--max-distance-m``): farther, it is refused or waits in the inbox."""

FarPhotos = Literal["inbox", "refuse"]


class FarFromSceneError(PlatformError):
    """A photo given for a scene lies farther than the allowed distance from every model of it."""


def scene_distance_m(platform: Platform, pose: CameraPose, scene_id: str, radius_m: float) -> float | None:
    """Geodesic distance from the camera to the nearest model extent of the scene (0 inside one),
    ``math.inf`` when every model of the scene lies farther than ``radius_m``, None when the scene has
    no model with an extent yet (then no distance can be checked)."""
    for near in platform.index.models_near(pose.latitude_deg, pose.longitude_deg, radius_m):
        if near.model.scene_id == scene_id:
            return near.distance_m
    if any(m.extent is not None for m in platform.index.list_model_briefs(scene_id)):
        return math.inf
    return None


def far_from_scene(platform: Platform, pose: CameraPose | None, scene_id: str, radius_m: float) -> str | None:
    """Why a photo does not belong to the scene by its position, or None when it may (or has none)."""
    if pose is None or scene_distance_m(platform, pose, scene_id, radius_m) != math.inf:
        return None
    return f"farther than {radius_m:g} m from every model of the scene it was given for"


def _prepare(
    platform: Platform,
    data: bytes,
    sha256: str,
    meta: ImageMetadata,
    *,
    filename: str,
    scene_id: str | None,
    author: str | None,
    scene_radius_m: float | None = None,
    far_photos: FarPhotos = "inbox",
    choosable_scenes: set[str] | None = None,
) -> ImageRecord:
    pose = meta.pose
    nearby = _nearby(platform, pose) if pose is not None else None
    scene = _choose_scene(platform, scene_id, nearby, choosable_scenes)
    inbox_reason = NO_SCENE_NEARBY
    if scene is not None and scene_id is not None and scene_radius_m is not None:
        far = far_from_scene(platform, pose, scene, scene_radius_m)
        if far is not None and far_photos == "refuse":
            raise FarFromSceneError(f"{far}: refused")
        if far is not None:
            scene, inbox_reason = None, f"{far}: the photo waits in the inbox"
    intrinsics = meta.intrinsics
    captured_at, captured_epoch = _iso(meta.captured_at)
    placed, depicts = _place(platform, scene, pose, intrinsics, nearby)
    status, problem = _status(scene, pose, meta.pose_problem, inbox_reason)
    keys = lake_keys(sha256)
    return ImageRecord(
        sha256=sha256, scene_id=scene, status=status, problem=problem, filename=filename, size_bytes=len(data), width_px=meta.width_px,
        height_px=meta.height_px, captured_at=captured_at, captured_epoch=captured_epoch,
        uploaded_at=utc_now(), author=author,
        lat=pose.latitude_deg if pose else None, lon=pose.longitude_deg if pose else None,
        alt=pose.altitude_m if pose else None, pose=pose.to_json() if pose else None,
        intrinsics=intrinsics.to_json(), placement=placed, original_key=keys["original"],
        web_key=keys["web"], thumb_key=keys["thumbnail"], depicts=depicts,
    )


def metadata_literal(meta: ImageMetadata) -> dict:
    """Every EXIF and XMP value of a photo and what the reader made of them, as the graph keeps
    them (``campata:metadata``)."""
    return {"exif": meta.exif, "xmp": meta.xmp, "make": meta.make, "model": meta.model,
            "pose_problem": meta.pose_problem, "captured_at_source": meta.captured_at_source,
            "warnings": list(meta.warnings)}


def _remove_objects(platform: Platform, store: ImageStore, sha256: str, keys: list[str]) -> None:
    left = []
    for key in keys:
        try:
            platform.lake.delete(key)
        except LakeError:
            left.append(key)
    if left:
        log.warning("could not remove %d lake objects of image %s; noted for later removal", len(left), sha256)
        store.note_orphans(sha256, left)


def sweep_orphans(platform: Platform, store: ImageStore) -> int:
    """Remove lake objects earlier failed ingests left behind (unless their image got stored since)."""
    removed = 0
    for key, sha in store.orphans():
        if store.exists(sha):
            store.forget_orphan(key)
            continue
        if store.claimed(sha):  # being ingested right now: its objects may be the live ones
            continue
        try:
            platform.lake.delete(key)
        except LakeError:
            return removed
        store.forget_orphan(key)
        removed += 1
    return removed


def ingest_image(
    platform: Platform,
    data: bytes,
    *,
    filename: str = "photo.jpg",
    scene_id: str | None = None,
    author: str | None = None,
    sha256: str | None = None,
    scene_radius_m: float | None = None,
    far_photos: FarPhotos = "inbox",
    choosable_scenes: set[str] | None = None,
) -> IngestOutcome:
    """Validate, register and store one photo (module docstring). All-or-nothing. ``sha256`` is
    the hex SHA-256 of ``data`` when the caller computed it already (the upload spooler does).
    With ``scene_id`` and ``scene_radius_m``, a photo farther than that from every model of the
    scene goes to the inbox (``far_photos="inbox"``) or is refused with :class:`FarFromSceneError`.
    Without ``scene_id``, the scene is chosen among ``choosable_scenes`` (None: every scene)."""
    settings = platform.settings
    image = open_jpeg(data, max_bytes=settings.max_image_upload_bytes, max_pixels=settings.max_image_pixels)
    if sha256 is None:
        sha256 = hashlib.sha256(data).hexdigest()
    store = image_store(platform)
    existing = store.get(sha256)
    if existing is not None:
        return IngestOutcome(existing, False)
    meta = read_metadata(image)
    renditions = make_renditions(image)
    record = _prepare(platform, data, sha256, meta, filename=filename, scene_id=scene_id, author=author,
                      scene_radius_m=scene_radius_m, far_photos=far_photos, choosable_scenes=choosable_scenes)
    metadata_json = metadata_literal(meta)
    # the claim is the ingest's write-ahead intent (the graph it writes to); one a dead process
    # left on these bytes is rolled back first (campata.services.image_recovery)
    graph = image_graph.graph_iri(record.scene_id)
    with store.claim(sha256, graph, recover=lambda dead: image_recovery.roll_back(platform, store, dead)) as mine:
        if not mine:
            stored = store.get(sha256)
            assert stored is not None
            return IngestOutcome(stored, False)
        written = [record.web_key, record.thumb_key, record.original_key]
        try:
            # The three objects are written side by side: each put mostly waits on fsync or the
            # network. On any error every key is removed again, written or not.
            puts = [
                _LAKE_POOL.submit(platform.lake.put_bytes, key, body, "image/jpeg")
                for key, body in zip(written, (renditions.web_jpeg, renditions.thumb_jpeg, data), strict=True)
            ]
            errors = [f.exception() for f in puts]
            first_error = next((e for e in errors if e is not None), None)
            if first_error is not None:
                raise first_error
            urls = {"original": platform.lake.url(record.original_key), "web": platform.lake.url(record.web_key),
                    "thumbnail": platform.lake.url(record.thumb_key)}
            author_iri = vocab.user_iri(author) if author else None
            triples = image_graph.image_triples(record, metadata=metadata_json, urls=urls, author_iri=author_iri)
            platform.graph.update(image_graph.insert_data(record.scene_id, triples))
            try:
                store.insert(record)
            except BaseException:
                platform.graph.update(image_graph.delete_data(record.scene_id, triples))
                raise
        except BaseException:
            _remove_objects(platform, store, sha256, written)
            raise
    try:
        sweep_orphans(platform, store)
    except Exception:  # noqa: BLE001 - best effort, the next ingest tries again
        log.exception("sweeping orphaned image objects failed")
    stored = store.get(sha256)
    assert stored is not None
    return IngestOutcome(stored, True)


# ---- queries --------------------------------------------------------------------------------------


def get_image(platform: Platform, sha256: str) -> ImageRecord:
    rec = image_store(platform).get(sha256)
    if rec is None:
        raise ImageNotFoundError(sha256)
    return rec


def list_images(platform: Platform, **filters) -> tuple[list[ImageRecord], int]:
    """Photos matching the filters of :meth:`ImageStore.query`, without their placement: a list
    does not show it, and its JSON is the largest of a record's (``get_image`` has it)."""
    return image_store(platform).query(placement=False, **filters)


def pose_from_json(d: dict) -> CameraPose:
    names = {f.name for f in fields(CameraPose)}
    values = {k: v for k, v in d.items() if k in names}
    values["notes"] = tuple(values.get("notes") or ())
    return CameraPose(**values)


def intrinsics_from_json(d: dict) -> Intrinsics:
    names = {f.name for f in fields(Intrinsics)}
    return Intrinsics(**{k: v for k, v in d.items() if k in names})


def placement_at(platform: Platform, rec: ImageRecord, distance_m: float) -> dict | None:
    """The photo's placement with the quad at ``distance_m`` along the optical axis."""
    if rec.pose is None or rec.pose.get("q_cameraToEnu") is None:
        return None
    if not (math.isfinite(distance_m) and distance_m > 0):
        raise PlacementError("distance_m must be a positive number of metres")
    pose = pose_from_json(rec.pose)
    models = _placed_models(platform, rec.scene_id, pose) if rec.scene_id is not None else []
    return placement(pose, intrinsics_from_json(rec.intrinsics), [(m.id, g) for m, g in models], distance_m)


_move_lock = threading.RLock()
"""Moves and deletions are rare: one at a time in this process, so that two of them cannot
interleave on one photo (a move must not write back the triples of a photo deleted meanwhile)."""


def delete_image(platform: Platform, sha256: str) -> None:
    """Remove one photo: its triples from the scene graph first (the record of truth), then its
    index rows, then its lake objects (any the lake cannot remove now are removed by a later ingest)."""
    store = image_store(platform)
    with _move_lock:  # a move of the same photo cannot put its triples back meanwhile
        rec = store.get(sha256)
        if rec is None:
            raise ImageNotFoundError(sha256)
        platform.graph.update(image_graph.delete_image(rec.scene_id, sha256))
        store.delete(sha256)
    _remove_objects(platform, store, sha256, [rec.original_key, rec.web_key, rec.thumb_key])


def delete_scene_images(platform: Platform, scene_id: str) -> int:
    """Remove every photo of a scene (for the scene's deletion); returns how many."""
    records, _ = image_store(platform).query(scene_id=scene_id, limit=1_000_000)
    for rec in records:
        delete_image(platform, rec.sha256)
    return len(records)


def move_image(platform: Platform, sha256: str, scene_id: str | None) -> ImageRecord:
    """Put a stored photo into the scene ``scene_id`` (None: into the inbox), with its placement,
    element links and status computed again for that scene's models. All-or-nothing."""
    import json

    store = image_store(platform)
    with _move_lock:
        old = store.get(sha256)
        if old is None:
            raise ImageNotFoundError(sha256)
        target = _existing_scene(platform, scene_id) if scene_id is not None else None
        pose = pose_from_json(old.pose) if old.pose is not None else None
        placed, depicts = _place(platform, target, pose, intrinsics_from_json(old.intrinsics))
        # The reader's reason is kept for a photo without position; a position makes it registered
        # once in a scene.
        status, problem = _status(target, pose, old.problem, MOVED_TO_INBOX)
        new = replace(old, scene_id=target, status=status, problem=problem, placement=placed, depicts=depicts)
        rows = platform.graph.select(image_graph.metadata_query(old.scene_id, sha256))
        if not rows:
            raise ImageNotFoundError(sha256)
        row = rows[0]
        metadata = json.loads(str(row["metadata"]))
        urls = {k: str(row[k]) for k in ("original", "web", "thumbnail")}
        author_iri = vocab.user_iri(old.author) if old.author else None
        new_triples = image_graph.image_triples(new, metadata=metadata, urls=urls, author_iri=author_iri)
        platform.graph.update(image_graph.move_image(old.scene_id, sha256, target, new_triples))
        try:
            store.move(new)
        except BaseException:
            old_triples = image_graph.image_triples(old, metadata=metadata, urls=urls, author_iri=author_iri)
            platform.graph.update(image_graph.move_image(target, sha256, old.scene_id, old_triples))
            raise
        # Read back under the lock: a deletion waiting for it could remove the photo in between.
        moved = store.get(sha256)
    if moved is None:
        raise ImageNotFoundError(sha256)
    return moved


def rebuild_image_index(platform: Platform, only: list[str] | None = None) -> int:
    """Rebuild the images' index tables from the scene graphs and the inbox graph (the record of
    truth) and return how many photos were indexed (``only``: just the photos of these hashes).
    Lake keys follow from the hashes (:func:`lake_keys`)."""
    import json

    values = "" if only is None else "VALUES ?sha { " + " ".join(string_literal(s) for s in only) + " }\n"
    rows = platform.graph.select(
        vocab.sparql_prefixes()
        + """SELECT ?img ?sha ?scene ?status ?problem ?title ?size ?w ?h ?created ?submitted ?creator ?intr
                    ?pose ?placement WHERE {
          ?img a campata:Image ; campata:sha256 ?sha ; campata:registrationStatus ?status ;
               dcterms:title ?title ; campata:byteSize ?size ; campata:widthPx ?w ; campata:heightPx ?h ;
               dcterms:dateSubmitted ?submitted ; campata:intrinsicsData ?intr .
          OPTIONAL { ?img campata:inScene ?scene }
          OPTIONAL { ?img campata:registrationProblem ?problem }
          OPTIONAL { ?img dcterms:created ?created }
          OPTIONAL { ?img dcterms:creator ?creator }
          OPTIONAL { ?img campata:pose/campata:poseData ?pose }
          OPTIONAL { ?img campata:placement/campata:placementData ?placement }
        """ + values + "}"
    )
    links = platform.graph.select(
        vocab.sparql_prefixes()
        + """SELECT ?sha ?model ?el ?score ?coverage ?visibility ?distance WHERE {
          ?d a campata:Depiction ; campata:image ?img ; campata:element ?el ; campata:inModel ?model ;
             campata:score ?score ; campata:coverage ?coverage ; campata:visibility ?visibility ;
             campata:distanceM ?distance . ?img campata:sha256 ?sha """ + values + "}"
    )
    boxes_by_model: dict[str, dict[str, tuple[str, str | None]]] = {}
    depicts: dict[str, list[Depicted]] = {}
    model_prefix = vocab.model_iri("")
    for r in links:
        model_id = str(r["model"])[len(model_prefix):]
        global_id = str(r["el"]).rsplit(":element:", 1)[-1]
        if model_id not in boxes_by_model:
            b = platform.index.element_boxes(model_id)
            boxes_by_model[model_id] = {g: (k, n) for g, k, n in zip(b.global_ids, b.ifc_classes, b.names, strict=True)}
        ifc_class, name = boxes_by_model[model_id].get(global_id, (None, None))
        depicts.setdefault(str(r["sha"]), []).append(Depicted(
            model_id, global_id, ifc_class, name, float(r["score"]), float(r["coverage"]),
            float(r["visibility"]), float(r["distance"])))
    store = image_store(platform)
    scene_prefix = vocab.scene_iri("")
    user_prefix = vocab.user_iri("")
    count = 0
    for r in rows:
        sha = str(r["sha"])
        pose = json.loads(r["pose"]) if r.get("pose") else None
        # The store may normalise the xsd:dateTime lexical form: format it as the ingest did.
        created, epoch = _iso(datetime.fromisoformat(str(r["created"]).replace("Z", "+00:00"))) \
            if r.get("created") else (None, None)
        keys = lake_keys(sha)
        rec = ImageRecord(
            sha256=sha, scene_id=unquote(str(r["scene"])[len(scene_prefix):]) if r.get("scene") else None,
            status=str(r["status"]),
            problem=str(r["problem"]) if r.get("problem") else None, filename=str(r["title"]),
            size_bytes=int(r["size"]), width_px=int(r["w"]), height_px=int(r["h"]), captured_at=created,
            captured_epoch=epoch, uploaded_at=_iso(datetime.fromisoformat(str(r["submitted"]).replace("Z", "+00:00")))[0],
            author=str(r["creator"])[len(user_prefix):] if r.get("creator") else None,
            lat=pose["latitude_deg"] if pose else None, lon=pose["longitude_deg"] if pose else None,
            alt=pose.get("altitude_m") if pose else None, pose=pose, intrinsics=json.loads(r["intr"]),
            placement=json.loads(r["placement"]) if r.get("placement") else None,
            original_key=keys["original"], web_key=keys["web"], thumb_key=keys["thumbnail"],
            depicts=sorted(depicts.get(sha, []), key=lambda d: (-d.score, d.distance_m)),
        )
        store.delete(sha)
        store.insert(rec)
        count += 1
    return count


def file_key(rec: ImageRecord, kind: str) -> str:
    return {"original": rec.original_key, "web": rec.web_key, "thumbnail": rec.thumb_key}[kind]
