"""The FastAPI application: mounts the routers of the services this process runs.

``campata serve`` runs them all in one process on the embedded stores (the embedded default); a
deployment can run one service per process with ``CAMPATA_SERVICES`` (see docker-compose.yml).
"""

from __future__ import annotations

from collections.abc import AsyncIterator
from contextlib import asynccontextmanager
from importlib import import_module

from fastapi import FastAPI
from fastapi.middleware.cors import CORSMiddleware
from starlette.middleware.gzip import GZipMiddleware

from campata.config import Settings, check_secrets, get_settings

SERVICE_ROUTERS: dict[str, tuple[str, ...]] = {
    "scenes": ("campata.api.routes.scenes", "campata.api.routes.models", "campata.api.routes.users",
               "campata.api.routes.organisations", "campata.api.routes.sign_in",
               "campata.api.routes.georeference", "campata.api.routes.sessions", "campata.api.routes.client",
               "campata.api.routes.client_settings", "campata.api.routes.backup"),
    "parser": ("campata.api.routes.jobs",),
    "images": ("campata.api.routes.images",),
    "sparql": ("campata.api.routes.sparql",),
    "ntrip": ("campata.api.routes.ntrip",),
}
"""Service name -> router modules it mounts. Every process also mounts the health router. The
browser client (``campata.api.routes.client``) comes with the scenes service, whose models API its
pages read first, and to which a deployment's proxy sends every path that is not an API prefix."""


GZIP_MINIMUM_BYTES = 1024
GZIP_LEVEL = 5
"""JSON answers are gzip-compressed when the request accepts it: a scene's 1,000 photos are about
2.3 MB of JSON and 0.2 MB compressed (level 5: 14 ms on this machine; level 9 gains 4 % for 2.5x
the time). Answers that set their own Content-Encoding (the IFC download, the client's assets)
pass through unchanged."""
GZIP_EXCLUDED_CONTENT_TYPES = ("text/event-stream", "image/*", "application/x-step", "application/gzip",
                               "application/zip", "application/octet-stream")
"""Already compressed (JPEG), streamed event by event (server-sent events), or compressed by their
own route when accepted (IFC)."""


def create_app(settings: Settings | None = None) -> FastAPI:
    settings = settings or get_settings()
    check_secrets(settings)

    @asynccontextmanager
    async def lifespan(app: FastAPI) -> AsyncIterator[None]:
        from campata.platform import open_platform

        platform = open_platform(settings)
        app.state.platform = platform
        try:
            yield
        finally:
            platform.close()

    app = FastAPI(
        title="Campata",
        summary="Open digital-twin platform for civil infrastructure inspection",
        version="0.1.0",
        openapi_url="/api/openapi.json",
        docs_url=None,  # campata.api.docs serves it without a CDN
        redoc_url=None,
        lifespan=lifespan,
    )
    app.state.settings = settings

    from campata.api.errors import install_error_handlers

    install_error_handlers(app)
    app.add_middleware(
        GZipMiddleware, minimum_size=GZIP_MINIMUM_BYTES, compresslevel=GZIP_LEVEL,
        exclude_content_types=GZIP_EXCLUDED_CONTENT_TYPES,
    )
    from campata.api.security_headers import SecurityHeadersMiddleware

    app.add_middleware(SecurityHeadersMiddleware, settings=settings)
    if settings.cors_origin_list:
        # Other sites' pages calling the API with a token (never cookies: no credentials mode).
        app.add_middleware(CORSMiddleware, allow_origins=settings.cors_origin_list, allow_credentials=False,
                           allow_methods=["GET", "HEAD", "POST", "PATCH", "DELETE"],
                           allow_headers=["Authorization", "Content-Type", "Accept"], max_age=600)
    from campata.api.docs import install_docs

    install_docs(app, app.openapi_url)
    app.include_router(import_module("campata.api.routes.health").router)

    if settings.https:
        app.include_router(import_module("campata.api.routes.tls").router)
    for service, modules in SERVICE_ROUTERS.items():
        if settings.service_enabled(service):
            for module in modules:
                app.include_router(import_module(module).router)
    return app
