"""A model's georeference revisions: the field corrections an inspector makes from the AR page
(height, optional yaw), with who, when and the registration state at the time, applied to
everyone; a manager reverts one. Viewers read the history; they cannot correct."""

from __future__ import annotations

from typing import Any, Literal

from fastapi import APIRouter, status
from fastapi.responses import JSONResponse
from pydantic import BaseModel, Field

from campata.api.deps import InspectorUser, ManagerUser, PlatformDep, ViewerUser, model_access
from campata.auth.roles import Role
from campata.services import access
from campata.services import georef_revisions as revisions
from campata.services import models as model_service
from campata.services.schemas import JobPublic, ModelPublic

router = APIRouter(prefix="/api/models", tags=["models"])


class RegistrationState(BaseModel):
    """The AR page's registration when the correction was made."""

    mode: Literal["rtk", "vio-only", "aligning", "uninitialized"] | None = None
    sigma_pos_m: float | None = Field(default=None, ge=0)
    sigma_alt_m: float | None = Field(default=None, ge=0)
    sigma_heading_deg: float | None = Field(default=None, ge=0)
    latitude_deg: float | None = Field(default=None, ge=-90, le=90)
    longitude_deg: float | None = Field(default=None, ge=-180, le=180)


class CorrectionCreate(BaseModel):
    height_offset_m: float = Field(description="Metres to move the model up (negative: down).")
    yaw_offset_deg: float = Field(default=0.0, description="Degrees to turn the model clockwise seen from above.")
    registration: RegistrationState = RegistrationState()
    expected_revision: int = Field(ge=0, description="The latest revision the correction was made against (0: none).")


class RevertCreate(BaseModel):
    expected_revision: int = Field(ge=0)


class RevisionPublic(BaseModel):
    number: int
    kind: Literal["correction", "revert"]
    author: str
    created_at: str
    georeference: dict[str, float]
    previous: dict[str, float]
    height_offset_m: float
    yaw_offset_deg: float
    registration: dict[str, Any]
    reverts: int | None
    reverted_by: int | None


class RevisionsPublic(BaseModel):
    data: list[RevisionPublic]
    count: int


class RevisionCreatedPublic(BaseModel):
    revision: RevisionPublic
    model: ModelPublic
    job: JobPublic | None


def _conflict(exc: Exception) -> JSONResponse:
    return JSONResponse({"detail": str(exc)}, status_code=status.HTTP_409_CONFLICT)


def _created(platform, rev, model, job) -> RevisionCreatedPublic:
    footprint = model_service.model_footprints(platform, [model]).get(model.id)
    return RevisionCreatedPublic(revision=RevisionPublic(**rev.to_json()), model=ModelPublic.of(model, footprint),
                                 job=JobPublic.of(job) if job else None)


@router.get("/{model_id}/georeference/revisions")
def read_georeference_revisions(model_id: str, platform: PlatformDep, user: ViewerUser) -> RevisionsPublic:
    """The model's georeference revisions, newest first: corrections and reverts, each with its
    author, time, offsets, the registration state it was made in and the values before it."""
    access.model_for(platform, user, model_id)
    found = revisions.list_revisions(platform, model_id)
    return RevisionsPublic(data=[RevisionPublic(**r.to_json()) for r in found], count=len(found))


@router.post("/{model_id}/georeference/corrections", status_code=status.HTTP_201_CREATED,
             dependencies=[model_access(Role.INSPECTOR)],
             responses={409: {"description": "Another revision came first, the model is being processed, or it has no georeference."}})
def create_georeference_correction(model_id: str, body: CorrectionCreate, platform: PlatformDep,
                                   user: InspectorUser) -> RevisionCreatedPublic:
    """Move the model's georeference up by ``height_offset_m`` (and turn it by ``yaw_offset_deg``) as
    a new revision; everyone gets the corrected georeference once its job has run."""
    try:
        rev, model, job = revisions.correct_georeference(
            platform, model_id, height_offset_m=body.height_offset_m, yaw_offset_deg=body.yaw_offset_deg,
            registration=body.registration.model_dump(exclude_none=True), author=user.name,
            expected_revision=body.expected_revision)
    except (revisions.StaleRevisionError, revisions.NotGeoreferencedError) as exc:
        return _conflict(exc)
    return _created(platform, rev, model, job)


@router.post("/{model_id}/georeference/revisions/{number}/revert", status_code=status.HTTP_201_CREATED,
             dependencies=[model_access(Role.MANAGER)],
             responses={409: {"description": "The revision is not the correction in force, or another came first."}})
def create_georeference_revert(model_id: str, number: int, body: RevertCreate, platform: PlatformDep,
                               user: ManagerUser) -> RevisionCreatedPublic:
    """Undo the correction in force (a manager): its previous georeference comes back, as a new revision."""
    try:
        rev, model, job = revisions.revert_correction(platform, model_id, number, author=user.name,
                                                      expected_revision=body.expected_revision)
    except (revisions.StaleRevisionError, revisions.NothingToRevertError) as exc:
        return _conflict(exc)
    return _created(platform, rev, model, job)
