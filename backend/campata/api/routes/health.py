"""Health: is each store answering? 200 when all are, 503 (with the failing ones named) otherwise."""

from __future__ import annotations

from fastapi import APIRouter, Request
from fastapi.responses import JSONResponse
from pydantic import BaseModel

router = APIRouter(prefix="/api", tags=["health"])


class StoreHealth(BaseModel):
    ok: bool
    kind: str
    detail: str | None = None


class HealthPublic(BaseModel):
    status: str
    graph: StoreHealth
    lake: StoreHealth
    index: StoreHealth
    jobs: dict[str, int]


@router.get("/health", response_model=HealthPublic, responses={503: {"model": HealthPublic}})
def read_health(request: Request) -> JSONResponse:
    """No token needed: load balancers and ``docker compose`` health checks call it."""
    platform = request.app.state.platform
    settings = platform.settings

    def probe(kind: str, check) -> StoreHealth:
        try:
            check()
            return StoreHealth(ok=True, kind=kind)
        except Exception as e:  # any failure is a reason to report unhealthy
            return StoreHealth(ok=False, kind=kind, detail=f"{type(e).__name__}: unavailable")

    graph = probe(settings.graph, lambda: platform.graph.ask("ASK { }"))
    lake = probe(settings.lake, platform.lake.ping)
    index = probe("sqlite", platform.index.ping)
    try:
        jobs = platform.index.job_counts()
    except Exception:
        jobs = {}
    ok = graph.ok and lake.ok and index.ok
    body = HealthPublic(status="ok" if ok else "unavailable", graph=graph, lake=lake, index=index, jobs=jobs)
    return JSONResponse(body.model_dump(), status_code=200 if ok else 503)
