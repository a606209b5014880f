"""Shared FastAPI dependencies, declared once as ``Annotated`` aliases.

Handlers read them as parameters (``graph: GraphDep``, ``user: ViewerUser``). The platform is
opened in the app's lifespan (:func:`campata.platform.open_platform`) and kept on ``app.state``.
"""

from __future__ import annotations

from typing import Annotated

from fastapi import Depends, Request

from campata.auth.dependencies import AdminUser, CurrentUser, InspectorUser, ManagerUser, User, ViewerUser
from campata.config import Settings
from campata.index import Index
from campata.platform import Platform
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
