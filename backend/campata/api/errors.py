"""The one place where typed domain errors become HTTP answers.

Every answer is JSON ``{"detail": "<message>"}`` with a message for the person who asked; no stack
trace, no server path. Store failures (graph store, lake) are 503 with ``Retry-After``: the request
can be repeated; a full lake is 507 (Insufficient Storage), repeatable once space is freed. Validation errors keep FastAPI's list in ``detail`` and add one readable
``message`` ("query parameter 'lat': Input should be less than or equal to 90").
"""

from __future__ import annotations

import logging

from fastapi import FastAPI, Request, status
from fastapi.exceptions import RequestValidationError
from fastapi.responses import JSONResponse

from campata.ifc.errors import GeoreferenceError, IfcError
from campata.services import errors as svc
from campata.services.access import OrganisationChoiceError, OrganisationRoleError
from campata.stores.graph.base import GraphStoreError, SparqlSyntaxError, SparqlTimeoutError
from campata.stores.lake.base import LakeError, LakeFullError, ObjectNotFoundError

log = logging.getLogger(__name__)

RETRY_AFTER_S = "5"

_STATUS: list[tuple[type[BaseException], int]] = [
    (svc.NotFoundError, status.HTTP_404_NOT_FOUND),
    (OrganisationRoleError, status.HTTP_403_FORBIDDEN),
    (OrganisationChoiceError, status.HTTP_422_UNPROCESSABLE_CONTENT),
    (svc.SceneExistsError, status.HTTP_409_CONFLICT),
    (svc.ModelBusyError, status.HTTP_409_CONFLICT),
    (svc.UploadTooLargeError, status.HTTP_413_CONTENT_TOO_LARGE),
    (svc.InvalidUploadError, status.HTTP_422_UNPROCESSABLE_CONTENT),
    (svc.InvalidGeoreferenceInputError, status.HTTP_422_UNPROCESSABLE_CONTENT),
    (svc.DeletionIncompleteError, status.HTTP_503_SERVICE_UNAVAILABLE),
    (GeoreferenceError, status.HTTP_422_UNPROCESSABLE_CONTENT),
    (IfcError, status.HTTP_422_UNPROCESSABLE_CONTENT),
    (SparqlSyntaxError, status.HTTP_400_BAD_REQUEST),
]
"""Domain error -> status; the first matching entry wins (subclasses before their bases)."""

_RETRYABLE = (svc.DeletionIncompleteError,)


def _answer(code: int, detail: object, *, retry: bool = False, extra: dict | None = None) -> JSONResponse:
    headers = {"Retry-After": RETRY_AFTER_S} if retry else None
    return JSONResponse({"detail": detail, **(extra or {})}, status_code=code, headers=headers)


def _validation_message(exc: RequestValidationError) -> str:
    parts = []
    for err in exc.errors():
        loc = [str(p) for p in err.get("loc", ())]
        where = loc[0] if loc else ""
        name = ".".join(loc[1:]) or where
        kind = {"query": "query parameter", "path": "path parameter", "body": "field", "header": "header"}.get(
            where, "value"
        )
        parts.append(f"{kind} {name!r}: {err.get('msg', 'invalid')}")
    return "; ".join(parts) or "invalid request"


def install_error_handlers(app: FastAPI) -> None:
    async def domain_error(request: Request, exc: Exception) -> JSONResponse:
        for cls, code in _STATUS:
            if isinstance(exc, cls):
                return _answer(code, str(exc), retry=isinstance(exc, _RETRYABLE))
        return await internal_error(request, exc)

    async def store_unavailable(request: Request, exc: Exception) -> JSONResponse:
        what = "graph store" if isinstance(exc, GraphStoreError) else "data lake"
        log.warning("%s unavailable during %s %s: %s", what, request.method, request.url.path, exc)
        if isinstance(exc, LakeFullError):
            return _answer(status.HTTP_507_INSUFFICIENT_STORAGE,
                           "the data lake is full: nothing was stored; upload again once space is freed", retry=True)
        return _answer(status.HTTP_503_SERVICE_UNAVAILABLE,
                       f"the {what} is unavailable; try again shortly", retry=True)

    async def query_timeout(request: Request, exc: Exception) -> JSONResponse:
        return _answer(status.HTTP_503_SERVICE_UNAVAILABLE, "the query ran past its time limit", retry=True)

    async def object_missing(request: Request, exc: Exception) -> JSONResponse:
        log.warning("lake object missing during %s %s: %s", request.method, request.url.path, exc)
        return _answer(status.HTTP_404_NOT_FOUND, "the stored file is missing")

    async def validation_error(request: Request, exc: RequestValidationError) -> JSONResponse:
        errors = [{k: v for k, v in e.items() if k in ("type", "loc", "msg")} for e in exc.errors()]
        return _answer(status.HTTP_422_UNPROCESSABLE_CONTENT, errors, extra={"message": _validation_message(exc)})

    async def internal_error(request: Request, exc: Exception) -> JSONResponse:
        log.error("unhandled error during %s %s", request.method, request.url.path, exc_info=exc)
        return _answer(status.HTTP_500_INTERNAL_SERVER_ERROR, "internal error; it was logged")

    for cls, _ in _STATUS:
        app.add_exception_handler(cls, domain_error)
    app.add_exception_handler(GraphStoreError, store_unavailable)
    app.add_exception_handler(LakeError, store_unavailable)
    app.add_exception_handler(SparqlTimeoutError, query_timeout)
    app.add_exception_handler(ObjectNotFoundError, object_missing)
    app.add_exception_handler(RequestValidationError, validation_error)
    app.add_exception_handler(Exception, internal_error)
