"""Scenes: create (manager), list and read (viewer), delete with their models (manager); the
models of a scene, and uploading an IFC model into it (inspector). Each role is the caller's in the
scene's organisation (:mod:`campata.services.access`): the scenes of other organisations are not
listed and answer 404."""

from __future__ import annotations

from fastapi import APIRouter, Request, Response, status

from campata.api.deps import InspectorUser, ManagerUser, PlatformDep, ViewerUser
from campata.api.forms import upload_form
from campata.auth.roles import Role
from campata.services import access
from campata.services import models as model_service
from campata.services import scenes as scene_service
from campata.names import clean_text
from campata.services.errors import InvalidGeoreferenceInputError, InvalidUploadError
from campata.services.schemas import (
    ModelPublic,
    ModelsPublic,
    ModelUploadPublic,
    SceneCreate,
    ScenePublic,
    ScenesPublic,
)
from campata.services.uploads import receive_multipart

router = APIRouter(prefix="/api/scenes", tags=["scenes"])

_UPLOAD_FORM = upload_form(
    "The IFC-SPF file (.ifc).",
    name={"type": "string", "description": "Display name (default: the file name)."},
    lat={"type": "number", "minimum": -90, "maximum": 90,
         "description": "Latitude of the model origin, degrees WGS-84."},
    lon={"type": "number", "minimum": -180, "maximum": 180,
         "description": "Longitude of the model origin, degrees WGS-84."},
    alt={"type": "number", "description": "Height of the model origin above mean sea level, m."},
    azimuth={"type": "number",
             "description": "Azimuth of the model's +Y axis, degrees clockwise from true North."},
)


def _for(user, scene: ScenePublic) -> ScenePublic:
    """The scene as ``user`` sees it: with their role in its organisation (the pages offer what it allows)."""
    role = user.role_in(scene.organisation)
    return scene.model_copy(update={"your_role": role.value if role is not None else None})


@router.post("", status_code=status.HTTP_201_CREATED)
def create_scene(body: SceneCreate, platform: PlatformDep, user: ManagerUser) -> ScenePublic:
    """A new scene in ``organisation`` (where the caller is a manager; by default the only one
    where they are)."""
    organisation = access.organisation_for_new_scene(user, body.organisation)
    return _for(user, ScenePublic.of(scene_service.create_scene(platform, body.name, body.description, organisation)))


@router.get("")
def read_scenes(platform: PlatformDep, user: ViewerUser) -> ScenesPublic:
    """Every scene, oldest first, each with its model and photo counts, the capture times of its
    earliest and latest photos (the latest is the date of the latest inspection), the WGS-84 extent
    of its georeferenced models and each model's own extent (for the overview map). A fixed number
    of index queries whatever the number of scenes."""
    scenes = scene_service.list_scenes(platform, access.readable_organisations(user))
    summaries = scene_service.scene_summaries(platform)
    empty = scene_service.SceneSummary()
    return ScenesPublic(data=[_for(user, ScenePublic.of(s, summaries.get(s.id, empty))) for s in scenes],
                        count=len(scenes))


@router.get("/{scene_id}")
def read_scene(scene_id: str, platform: PlatformDep, user: ViewerUser) -> ScenePublic:
    """One scene, summed up as in the scenes list."""
    scene = access.scene_for(platform, user, scene_id)
    summary = scene_service.scene_summaries(platform, scene.id).get(scene.id, scene_service.SceneSummary())
    return _for(user, ScenePublic.of(scene, summary))


@router.delete("/{scene_id}", status_code=status.HTTP_204_NO_CONTENT)
def delete_scene(scene_id: str, platform: PlatformDep, user: ManagerUser) -> Response:
    access.scene_for(platform, user, scene_id, Role.MANAGER)
    scene_service.delete_scene(platform, scene_id)
    return Response(status_code=status.HTTP_204_NO_CONTENT)


@router.get("/{scene_id}/models")
def read_scene_models(scene_id: str, platform: PlatformDep, user: ViewerUser) -> ModelsPublic:
    access.scene_for(platform, user, scene_id)
    models = model_service.list_models(platform, scene_id)
    footprints = model_service.model_footprints(platform, models)
    return ModelsPublic(data=[ModelPublic.of(m, footprints.get(m.id)) for m in models], count=len(models))


def _number(fields: dict[str, str], name: str) -> float | None:
    raw = fields.get(name)
    if raw is None or raw.strip() == "":
        return None
    try:
        return float(raw)
    except ValueError:
        raise InvalidGeoreferenceInputError(f"form field {name!r} must be a number, got {raw!r}") from None


MODEL_NAME_MAX = 200
"""As for a name given in a PATCH (``ModelUpdate``)."""


def _model_name(fields: dict[str, str]) -> str | None:
    try:
        name = clean_text(fields.get("name") or "", "the model name")
    except ValueError as error:
        raise InvalidUploadError(f"{error}; nothing was stored") from None
    if len(name) > MODEL_NAME_MAX:
        raise InvalidUploadError(f"the model name is longer than {MODEL_NAME_MAX} characters; nothing was stored")
    return name or None


@router.post(
    "/{scene_id}/models",
    status_code=status.HTTP_202_ACCEPTED,
    openapi_extra=_UPLOAD_FORM,
    responses={200: {"model": ModelUploadPublic, "description": "The scene already holds this file."},
               413: {"description": "The file is larger than the upload limit."},
               422: {"description": "Not an IFC file, truncated, unknown schema, or bad georeference."}},
)
async def create_model(scene_id: str, request: Request, response: Response, platform: PlatformDep,
                       user: InspectorUser) -> ModelUploadPublic:
    """Upload an IFC model (multipart/form-data, part ``file``), optionally with its georeference
    (``lat``, ``lon``, ``alt``, ``azimuth``). Parsing runs as a job: follow ``job_id`` at
    ``/api/jobs/{id}`` or ``/api/jobs/{id}/events``. 202 for a new model, 200 when the scene
    already holds the same file (same SHA-256)."""
    from starlette.concurrency import run_in_threadpool

    access.scene_for(platform, user, scene_id, Role.INSPECTOR)
    limit = platform.settings.max_ifc_upload_bytes
    declared = request.headers.get("content-length")
    if declared is not None and declared.isdigit() and int(declared) > limit + 64 * 1024:
        from campata.services.errors import UploadTooLargeError

        raise UploadTooLargeError(limit)
    received = await receive_multipart(request.headers.get("content-type"), request.stream(),
                                       platform.tmp_dir, limit)
    try:
        fields = received.fields
        georef = model_service.explicit_georeference(
            _number(fields, "lat"), _number(fields, "lon"), _number(fields, "alt"), _number(fields, "azimuth")
        )
        name = _model_name(fields)
    except BaseException:
        received.discard()
        raise
    model, created = await run_in_threadpool(
        model_service.import_file, platform, scene_id, received, name=name,
        georeference=georef,
    )
    if not created:
        response.status_code = status.HTTP_200_OK
    response.headers["Location"] = f"/api/models/{model.id}"
    return ModelUploadPublic(**ModelPublic.of(model).model_dump(), created=created)
