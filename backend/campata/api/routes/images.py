"""Images: upload a photo with its pose, move a photo to another scene or out of the inbox, delete
a photo (inspector); list photos by scene, inbox, element, time range and bounding box, read one
photo's pose, placement, depicted elements and files (viewer).

A photo for which no scene can be chosen (no ``scene_id`` sent, and no position or no model within
200 m of it in a scene the uploader adds photos to) is stored anyway, as "unregistered", in the
inbox: its ``scene_id`` is null and ``GET /api/images?inbox=true`` lists it (to its uploader and the
platform admins) until ``PATCH /api/images/{id}`` puts it in a scene. Every other photo is read by
the members of its scene's organisation and changed by its inspectors and managers
(:mod:`campata.services.access`)."""

from __future__ import annotations

import asyncio
import contextlib
import contextvars
import os
import threading
from concurrent.futures import ThreadPoolExecutor
from datetime import UTC, datetime
from typing import Annotated, Literal

from fastapi import APIRouter, Depends, Query, Request, Response, status
from fastapi.responses import JSONResponse, StreamingResponse
from pydantic import BaseModel, Field

from campata.api.deps import InspectorUser, PlatformDep, ViewerUser
from campata.api.forms import upload_form
from campata.auth.roles import Role
from campata.auth.store import User
from campata.services import access
from campata.services import images as image_service
from campata.images.placement import PlacementError
from campata.index.images import ClaimTimeoutError, ImageRecord
from campata.images.validate import ImageRejectedError, ImageTooLargeError
from campata.services.errors import InvalidUploadError, UploadTooLargeError
from campata.services.models import iter_stream
from campata.services.uploads import receive_multipart

router = APIRouter(prefix="/api/images", tags=["images"])

FileKind = Literal["original", "web", "thumbnail"]


class DepictedPublic(BaseModel):
    model_id: str
    global_id: str
    ifc_class: str | None
    name: str | None
    score: float
    coverage: float
    visibility: float
    distance_m: float


class ImagePublic(BaseModel):
    id: str
    """The SHA-256 of the original bytes."""
    scene_id: str | None
    """None while the photo is in the platform-wide inbox."""
    status: Literal["registered", "unregistered"]
    problem: str | None
    filename: str
    size_bytes: int
    width_px: int
    height_px: int
    captured_at: str | None
    uploaded_at: str
    author: str | None
    latitude_deg: float | None
    longitude_deg: float | None
    altitude_m: float | None
    pose: dict | None
    intrinsics: dict
    placement: dict | None
    depicts: list[DepictedPublic] | None
    """The elements the photo shows; null in lists asked for with ``depicts=false``."""
    urls: dict[str, str]


class ImageUploadPublic(ImagePublic):
    created: bool


class ImagesPublic(BaseModel):
    data: list[ImagePublic]
    count: int


class ImageMove(BaseModel):
    scene_id: str | None = Field(min_length=1)
    """The scene to put the photo in; null puts it back into the inbox."""


def _urls(platform, rec: ImageRecord) -> dict[str, str]:
    out = {}
    for kind in ("original", "web", "thumbnail"):
        url = platform.lake.presigned_url(image_service.file_key(rec, kind)) if platform.lake.presigns_urls else None
        out[kind] = url or f"/api/images/{rec.sha256}/file/{kind}"
    return out


def _public(platform, rec: ImageRecord, *, full: bool = True, depicts: bool = True) -> dict:
    return dict(
        id=rec.sha256, scene_id=rec.scene_id, status=rec.status, problem=rec.problem, filename=rec.filename,
        size_bytes=rec.size_bytes, width_px=rec.width_px, height_px=rec.height_px, captured_at=rec.captured_at,
        uploaded_at=rec.uploaded_at, author=rec.author, latitude_deg=rec.lat, longitude_deg=rec.lon,
        altitude_m=rec.alt, pose=rec.pose, intrinsics=rec.intrinsics, placement=rec.placement if full else None,
        depicts=[d.__dict__ for d in rec.depicts] if depicts else None,
        urls=_urls(platform, rec),
    )


def _rejected(exc: ImageRejectedError) -> JSONResponse:
    return JSONResponse({"detail": str(exc), "reason": exc.reason}, status_code=exc.status_code)


_UPLOAD_FORM = upload_form(
    "The JPEG photo.",
    scene_id={"type": "string",
              "description": "Scene to put it in (default: the scene of the nearest model "
                             "within 200 m of the photo's position; without position or "
                             "without a model that near, the platform-wide inbox)."},
)


INGEST_SLOTS = max(2, os.cpu_count() or 2)
"""Ingests that run at once in a serving process (one per core). Each is CPU work (decode, web copy,
thumbnail, placement) for a worker thread; more at once would only queue for the cores while
holding the thread pool the reads need: the uploads beyond these wait here, in the event loop,
costing nothing, so uploads cannot starve reads."""


INGEST_NICE = 10
"""How much lower the CPU priority of the ingest threads is than that of the threads serving reads,
in nice(2) steps (Linux schedules each thread by its own nice value): the decoding, resizing and
encoding of uploads, which run outside the GIL, yield the cores to the reads instead of sharing
them equally."""

_ingest_executor: ThreadPoolExecutor | None = None
_ingest_executor_lock = threading.Lock()


def _lower_own_priority() -> None:
    thread = threading.get_native_id()
    with contextlib.suppress(OSError, AttributeError):  # not Linux, or not allowed: ingest at the same priority
        os.setpriority(os.PRIO_PROCESS, thread, os.getpriority(os.PRIO_PROCESS, thread) + INGEST_NICE)


def _ingest_threads() -> ThreadPoolExecutor:
    """The process's ingest threads (INGEST_SLOTS of them, at INGEST_NICE lower priority)."""
    global _ingest_executor
    with _ingest_executor_lock:
        if _ingest_executor is None:
            _ingest_executor = ThreadPoolExecutor(INGEST_SLOTS, thread_name_prefix="campata-ingest",
                                                  initializer=_lower_own_priority)
        return _ingest_executor


def _ingest_slots(app) -> asyncio.Semaphore:
    slots = getattr(app.state, "ingest_slots", None)
    if slots is None:
        slots = app.state.ingest_slots = asyncio.Semaphore(INGEST_SLOTS)
    return slots


@router.post(
    "",
    status_code=status.HTTP_201_CREATED,
    openapi_extra=_UPLOAD_FORM,
    responses={200: {"description": "The same bytes were stored before: the existing record."},
               413: {"description": "Over the byte or pixel limit."}, 415: {"description": "Not a JPEG."},
               404: {"description": "The scene_id sent names no scene."},
               422: {"description": "A truncated or corrupt JPEG."},
               503: {"description": "A store is unavailable; nothing was stored, retry."}},
)
async def create_image(request: Request, response: Response, platform: PlatformDep,
                       user: InspectorUser) -> ImageUploadPublic:
    limit = platform.settings.max_image_upload_bytes
    declared = request.headers.get("content-length")
    if declared and declared.isdigit() and int(declared) > limit + 64 * 1024:
        return _rejected(ImageTooLargeError(f"the photo is larger than the limit of {limit} bytes"))
    try:
        received = await receive_multipart(request.headers.get("content-type"), request.stream(),
                                           platform.tmp_dir, limit, what="JPEG photo")
    except UploadTooLargeError:
        return _rejected(ImageTooLargeError(f"the photo is larger than the limit of {limit} bytes"))
    except InvalidUploadError as exc:
        return _rejected(ImageRejectedError(str(exc)))
    scene_id = (received.fields.get("scene_id") or "").strip() or None
    try:
        if scene_id is not None:
            access.scene_for(platform, user, scene_id, Role.INSPECTOR)
        choosable = access.scene_ids_with(platform, user, Role.INSPECTOR)
    except BaseException:
        received.discard()
        raise

    def ingest() -> image_service.IngestOutcome:
        try:
            data = received.path.read_bytes()
        finally:
            received.discard()
        return image_service.ingest_image(platform, data, filename=received.filename or "photo.jpg",
                                          scene_id=scene_id, author=user.name, sha256=received.sha256,
                                          choosable_scenes=choosable)

    try:
        async with _ingest_slots(request.app):
            outcome = await asyncio.get_running_loop().run_in_executor(
                _ingest_threads(), contextvars.copy_context().run, ingest)
    except ImageRejectedError as exc:
        return _rejected(exc)
    except ClaimTimeoutError as exc:
        return JSONResponse({"detail": str(exc)}, status_code=503, headers={"Retry-After": "5"})
    if not outcome.created and not access.may_read_upload(platform, user, outcome.record.scene_id,
                                                         outcome.record.author):
        return JSONResponse({"detail": "this photo is stored already, where you cannot see it; nothing was stored"},
                            status_code=status.HTTP_409_CONFLICT)
    if not outcome.created:
        response.status_code = status.HTTP_200_OK
    response.headers["Location"] = f"/api/images/{outcome.record.sha256}"
    return ImageUploadPublic(**_public(platform, outcome.record), created=outcome.created)


def _epoch(value: datetime | None) -> float | None:
    if value is None:
        return None
    return (value if value.tzinfo else value.replace(tzinfo=UTC)).timestamp()


@router.get("")
def read_images(
    platform: PlatformDep,
    user: ViewerUser,
    scene_id: str | None = None,
    inbox: Annotated[bool | None, Query(
        description="true: only the photos of the platform-wide inbox (in no scene: no scene was given and "
                    "none could be chosen from their position); false: only photos in a scene.")] = None,
    element: Annotated[str | None, Query(description="IFC GlobalId of an element the photos depict.")] = None,
    model_id: Annotated[str | None, Query(
        description="Only photos depicting an element of this model (with element=: that model's element).")] = None,
    time_from: Annotated[datetime | None, Query(alias="from", description="Captured at or after (ISO 8601).")] = None,
    time_to: Annotated[datetime | None, Query(alias="to", description="Captured at or before (ISO 8601).")] = None,
    bbox: Annotated[str | None, Query(description="min_lon,min_lat,max_lon,max_lat (degrees WGS-84).")] = None,
    status_: Annotated[Literal["registered", "unregistered"] | None, Query(alias="status")] = None,
    order: Annotated[Literal["newest", "oldest"], Query(
        description="By capture time: newest first (default) or oldest first; photos without one come last.")] = "newest",
    limit: Annotated[int, Query(ge=1, le=1000)] = 100,
    offset: Annotated[int, Query(ge=0)] = 0,
    depicts: Annotated[bool, Query(
        description="false: leave out each photo's element links (a scene view of 1,000 photos gets a "
                    "fraction of the bytes, and asks for one photo's links when it is selected).")] = True,
) -> ImagesPublic:
    """Photos matching every given filter, newest capture first (``order=oldest``: oldest first),
    each with its pose, intrinsics, element links and file URLs: a scene's photos (up to 1,000 per
    page; ``count`` is the total) come in one request. ``inbox=true`` lists the
    platform-wide inbox: photos stored with no scene (no ``scene_id`` sent, and no position or no
    model within 200 m of it), which ``PATCH /api/images/{id}`` moves into a scene. A scene's own
    photos without a usable pose are ``scene_id=...&status=unregistered``."""
    if inbox and scene_id is not None:
        return JSONResponse({"detail": "inbox=true lists the photos in no scene: do not send scene_id with it"},
                            status_code=422)
    start, end = _epoch(time_from), _epoch(time_to)
    if start is not None and end is not None and start > end:
        return JSONResponse({"detail": f"from ({time_from.isoformat()}) is after to ({time_to.isoformat()})"},
                            status_code=422)
    box = None
    if bbox is not None:
        try:
            parts = [float(v) for v in bbox.split(",")]
        except ValueError:
            parts = []
        if len(parts) != 4 or not (-90 <= parts[1] <= parts[3] <= 90) or not all(-180 <= parts[i] <= 180 for i in (0, 2)):
            return JSONResponse(
                {"detail": "bbox must be min_lon,min_lat,max_lon,max_lat in degrees with min_lat <= max_lat"},
                status_code=422,
            )
        box = (parts[0], parts[1], parts[2], parts[3])
    records, total = image_service.list_images(
        platform, scene_id=scene_id, inbox=inbox, global_id=element, model_id=model_id,
        time_from_epoch=start, time_to_epoch=end, bbox=box, status=status_,
        limit=limit, offset=offset, oldest_first=order == "oldest",
        organisations=access.readable_organisations(user), inbox_author=user.name,
    )
    # validated at once from plain dicts (pydantic-core), not object by object: a page of a scene's
    # photos holds hundreds of element links
    return ImagesPublic.model_validate(
        {"data": [_public(platform, r, full=False, depicts=depicts) for r in records], "count": total})


def _readable_image(platform, user: User, image_id: str) -> ImageRecord:
    """The photo, when the caller reads it (:func:`campata.services.access.may_read_upload`), else 404."""
    rec = image_service.get_image(platform, image_id)
    if not access.may_read_upload(platform, user, rec.scene_id, rec.author):
        raise image_service.ImageNotFoundError(image_id)
    return rec


def _changeable_image(platform, user: User, image_id: str) -> ImageRecord:
    """The photo, when the caller may move or delete it: 404 when they cannot even read it, 403 when
    they read it only."""
    rec = _readable_image(platform, user, image_id)
    if not access.may_change_upload(platform, user, rec.scene_id, rec.author):
        raise access.OrganisationRoleError("changing this photo needs the inspector role in its scene's organisation")
    return rec


@router.get("/{image_id}")
def read_image(image_id: str, platform: PlatformDep, user: ViewerUser) -> ImagePublic:
    return ImagePublic(**_public(platform, _readable_image(platform, user, image_id)))


@router.get("/{image_id}/placement")
def read_image_placement(
    image_id: str,
    platform: PlatformDep,
    user: ViewerUser,
    distance_m: Annotated[float, Query(gt=0, le=10_000, description="Quad distance along the optical axis.")] = 5.0,
) -> dict:
    rec = _readable_image(platform, user, image_id)
    try:
        placed = image_service.placement_at(platform, rec, distance_m)
    except PlacementError as exc:
        return JSONResponse({"detail": str(exc)}, status_code=422)
    if placed is None:
        return JSONResponse({"detail": "the photo has no orientation, so it has no placement"}, status_code=404)
    return placed


@router.get("/{image_id}/file/{kind}", response_class=StreamingResponse,
            responses={200: {"content": {"image/jpeg": {}}}})
def read_image_file(image_id: str, kind: FileKind, platform: PlatformDep, user: ViewerUser) -> StreamingResponse:
    rec = _readable_image(platform, user, image_id)
    stream = platform.lake.open(image_service.file_key(rec, kind))
    headers = {"Cache-Control": "private, max-age=31536000, immutable"}
    if kind == "original":
        headers["Content-Disposition"] = f'inline; filename="{rec.sha256[:16]}.jpg"'
    return StreamingResponse(iter_stream(stream), media_type="image/jpeg", headers=headers)


def _may_change_image(image_id: str, platform: PlatformDep, user: InspectorUser) -> None:
    """Before the body is read: 404 for a photo the caller cannot see, 403 for one they only read."""
    _changeable_image(platform, user, image_id)


@router.patch(
    "/{image_id}",
    dependencies=[Depends(_may_change_image)],
    responses={404: {"description": "No such photo, or no such scene."},
               503: {"description": "A store is unavailable; nothing changed, retry."}},
)
def move_image(image_id: str, body: ImageMove, platform: PlatformDep, user: InspectorUser) -> ImagePublic:
    """Move a photo from the inbox (or from its scene) into a scene, or back into the inbox
    (``scene_id`` null). Its placement and element links are computed again for the georeferenced
    models of the new scene within 200 m, and its status follows: registered when it has a position
    and a scene. All-or-nothing across the graph and the index."""
    if body.scene_id is not None:
        access.scene_for(platform, user, body.scene_id, Role.INSPECTOR)
    rec = image_service.move_image(platform, image_id, body.scene_id)
    return ImagePublic(**_public(platform, rec))


@router.delete("/{image_id}", status_code=status.HTTP_204_NO_CONTENT)
def delete_image(image_id: str, platform: PlatformDep, user: InspectorUser) -> Response:
    _changeable_image(platform, user, image_id)
    image_service.delete_image(platform, image_id)
    return Response(status_code=status.HTTP_204_NO_CONTENT)
