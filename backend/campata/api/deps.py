"""Shared FastAPI dependencies, declared once as ``Annotated`` aliases.

Handlers read them as parameters (``graph: GraphDep``, ``user: ViewerUser``). The platform is
opened in the app's lifespan (:func:`campata.platform.open_platform`) and kept on ``app.state``.
"""

from __future__ import annotations

from typing import Annotated

from fastapi import Depends, Request

from campata.auth.dependencies import (
    AdminUser,
    CurrentUser,
    InspectorUser,
    ManagerUser,
    User,
    ViewerUser,
    require_role,
)
from campata.auth.roles import Role
from campata.config import Settings
from campata.index import Index
from campata.platform import Platform
from campata.services import access
from campata.stores.graph.base import GraphStore
from campata.stores.lake.base import Lake

__all__ = [
    "AdminUser",
    "CurrentUser",
    "GraphDep",
    "IndexDep",
    "InspectorUser",
    "LakeDep",
    "ManagerUser",
    "model_access",
    "PlatformDep",
    "SettingsDep",
    "User",
    "ViewerUser",
]


def get_platform(request: Request) -> Platform:
    return request.app.state.platform


def get_settings(request: Request) -> Settings:
    return request.app.state.settings


def get_graph(request: Request) -> GraphStore:
    return get_platform(request).graph


def get_lake(request: Request) -> Lake:
    return get_platform(request).lake


def get_index(request: Request) -> Index:
    return get_platform(request).index


PlatformDep = Annotated[Platform, Depends(get_platform)]
SettingsDep = Annotated[Settings, Depends(get_settings)]
GraphDep = Annotated[GraphStore, Depends(get_graph)]
LakeDep = Annotated[Lake, Depends(get_lake)]
IndexDep = Annotated[Index, Depends(get_index)]


def model_access(required: Role):
    """A dependency for routes on ``/api/models/{model_id}``: 404 unless the model belongs to one of
    the caller's organisations, 403 when their role there is below ``required``. Declared in the
    route's ``dependencies``, it is answered before the request body is read or judged."""

    def check_model_access(model_id: str, platform: PlatformDep,
                           user: User = Depends(require_role(required))) -> None:  # noqa: B008 - a closure's dependency
        access.check_model(platform, user, model_id, required)

    return Depends(check_model_access)
