"""Background jobs: their state by polling, or as server-sent events until they finish."""

from __future__ import annotations

import asyncio
import json
from collections.abc import AsyncIterator

from fastapi import APIRouter, Request
from sse_starlette import EventSourceResponse

from campata.api.deps import PlatformDep, ViewerUser
from campata.auth.store import User
from campata.services import access
from campata.services.errors import JobNotFoundError, ModelNotFoundError
from campata.services.schemas import JobPublic

router = APIRouter(prefix="/api/jobs", tags=["jobs"])

POLL_S = 0.25


def _readable_job(platform, user: User, job_id: str):
    """The job, when the caller reads its model's organisation (a job of no model: admins only)."""
    job = platform.index.get_job(job_id)
    if job is None or (job.model_id is None and not user.platform_admin):
        raise JobNotFoundError(job_id)
    if job.model_id is not None:
        try:
            access.check_model(platform, user, job.model_id)
        except ModelNotFoundError:
            if not user.platform_admin:
                raise JobNotFoundError(job_id) from None
    return job


@router.get("/{job_id}")
def read_job(job_id: str, platform: PlatformDep, user: ViewerUser) -> JobPublic:
    return JobPublic.of(_readable_job(platform, user, job_id))


@router.get("/{job_id}/events", response_class=EventSourceResponse,
            responses={200: {"content": {"text/event-stream": {}},
                             "description": "`progress` events with the JobPublic JSON, then one `done` or `failed`."}})
async def read_job_events(job_id: str, request: Request, platform: PlatformDep, user: ViewerUser) -> EventSourceResponse:
    """Server-sent events (HTML Living Standard §9.2): an event ``progress`` each time the stage or
    percent changes, then ``done`` or ``failed``, each carrying the job as JSON; then the stream ends."""
    _readable_job(platform, user, job_id)

    async def events() -> AsyncIterator[dict]:
        last = None
        while True:
            job = platform.index.get_job(job_id)
            if job is None:
                yield {"event": "failed", "data": json.dumps({"id": job_id, "message": "the job was removed"})}
                return
            public = JobPublic.of(job)
            state = (public.status, public.stage, public.percent, public.message)
            if job.finished:
                yield {"event": job.status, "id": job.updated_at, "data": public.model_dump_json()}
                return
            if state != last:
                yield {"event": "progress", "id": job.updated_at, "data": public.model_dump_json()}
                last = state
            if await request.is_disconnected():
                return
            await asyncio.sleep(POLL_S)

    return EventSourceResponse(events(), ping=15)
