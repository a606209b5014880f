"""Recorded field sessions: the AR page uploads its session log (inspector); they are listed, read
and downloaded (viewer) to be replayed by ``campata-replay`` or the page harness."""

from __future__ import annotations

from typing import Any

from fastapi import APIRouter, Request, Response, status
from fastapi.responses import JSONResponse, StreamingResponse
from pydantic import BaseModel

from campata.api.deps import InspectorUser, PlatformDep, ViewerUser
from campata.auth.roles import Role
from campata.auth.store import User
from campata.services import access
from campata.services import sessions as session_service
from campata.services.models import iter_stream

router = APIRouter(prefix="/api/sessions", tags=["sessions"])

MAX_SESSION_BYTES = 512 * 1024 * 1024
"""An hour at 60 Hz with the receiver's bytes is some 60 MB; far more is not a session."""


class SessionPublic(BaseModel):
    id: str
    """The SHA-256 of the log's bytes."""
    author: str
    uploaded_at: str
    size_bytes: int
    duration_s: float
    records: dict[str, int]
    source: str
    created: str | None
    receiver: dict[str, Any] | None
    device: dict[str, Any] | None
    start_latitude_deg: float | None
    start_longitude_deg: float | None
    scene_id: str | None
    url: str


class SessionUploadPublic(SessionPublic):
    created_now: bool


class SessionsPublic(BaseModel):
    data: list[SessionPublic]
    count: int


def _public(s: session_service.SessionSummary) -> dict:
    return {**s.to_json(), "url": f"/api/sessions/{s.id}/file"}


@router.post("", status_code=status.HTTP_201_CREATED,
             openapi_extra={"requestBody": {"required": True, "content": {"application/jsonl": {"schema": {"type": "string"}}}}},
             responses={200: {"description": "The same log was stored before: the existing record."},
                        413: {"description": "Larger than the limit."}, 422: {"description": "Not a session log."}})
async def create_session(request: Request, response: Response, platform: PlatformDep, user: InspectorUser) -> SessionUploadPublic:
    """Store a session log (JSON Lines, a meta line first), named by its SHA-256."""
    chunks, size = [], 0
    async for chunk in request.stream():
        size += len(chunk)
        if size > MAX_SESSION_BYTES:
            return JSONResponse({"detail": f"the session log is larger than the limit of {MAX_SESSION_BYTES} bytes"}, status_code=413)
        chunks.append(chunk)
    try:
        summary, created = session_service.create_session(
            platform, b"".join(chunks), author=user.name,
            choosable_scenes=access.scene_ids_with(platform, user, Role.INSPECTOR))
    except session_service.InvalidSessionError as exc:
        return JSONResponse({"detail": str(exc)}, status_code=status.HTTP_422_UNPROCESSABLE_CONTENT)
    if not created and not access.may_read_upload(platform, user, summary.scene_id, summary.author):
        return JSONResponse({"detail": "this session log is stored already, where you cannot see it"},
                            status_code=status.HTTP_409_CONFLICT)
    if not created:
        response.status_code = status.HTTP_200_OK
    response.headers["Location"] = f"/api/sessions/{summary.id}"
    return SessionUploadPublic(**_public(summary), created_now=created)


@router.get("")
def read_sessions(platform: PlatformDep, user: ViewerUser, scene_id: str | None = None) -> SessionsPublic:
    """Sessions the caller reads (those of their organisations' scenes, and their own in no scene),
    newest upload first (only a scene's with ``scene_id``)."""
    found = [s for s in session_service.list_sessions(platform, scene_id)
             if access.may_read_upload(platform, user, s.scene_id, s.author)]
    return SessionsPublic(data=[SessionPublic(**_public(s)) for s in found], count=len(found))


def _readable_session(platform, user: User, session_id: str) -> session_service.SessionSummary:
    """The session, when the caller reads it (as a photo: :func:`campata.services.access.may_read_upload`), else 404."""
    found = session_service.get_session(platform, session_id)
    if not access.may_read_upload(platform, user, found.scene_id, found.author):
        raise session_service.SessionNotFoundError(session_id)
    return found


@router.get("/{session_id}")
def read_session(session_id: str, platform: PlatformDep, user: ViewerUser) -> SessionPublic:
    return SessionPublic(**_public(_readable_session(platform, user, session_id)))


@router.get("/{session_id}/file", response_class=StreamingResponse,
            responses={200: {"content": {"application/jsonl": {}}, "description": "The log as uploaded."}})
def read_session_file(session_id: str, platform: PlatformDep, user: ViewerUser) -> StreamingResponse:
    """Download the log, byte for byte as uploaded."""
    _readable_session(platform, user, session_id)
    stream = session_service.open_session(platform, session_id)
    return StreamingResponse(iter_stream(stream), media_type="application/jsonl",
                             headers={"Content-Disposition": f'attachment; filename="session-{session_id[:12]}.jsonl"'})
