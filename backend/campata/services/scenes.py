"""Scenes use cases: create, list, read, delete (with every model in the scene).

A scene is one named graph (its IRI is :func:`campata.vocab.scene_iri`) holding the scene and the
catalogue entries of its models; the index keeps a derived copy for fast listing.
"""

from __future__ import annotations

import uuid
from typing import TYPE_CHECKING

from campata.index import DuplicateSceneNameError, SceneRecord, utc_now
from campata.services import catalogue
from campata.services import models as model_service
from campata.services.errors import SceneExistsError, SceneNotFoundError

if TYPE_CHECKING:
    from campata.platform import Platform


def create_scene(platform: Platform, name: str, description: str = "") -> SceneRecord:
    """Create a scene. Names are unique regardless of case (409 otherwise). The index row claims
    the name first, then the scene graph is written; a failure of the graph removes the row."""
    scene = SceneRecord(id=uuid.uuid4().hex, name=name.strip(), description=description, created_at=utc_now())
    try:
        platform.index.insert_scene(scene)
    except DuplicateSceneNameError:
        raise SceneExistsError(f"a scene named {scene.name!r} exists already") from None
    try:
        catalogue.insert_scene(platform.graph, scene)
    except BaseException:
        platform.index.delete_scene(scene.id)
        raise
    return get_scene(platform, scene.id)


def get_scene(platform: Platform, scene_id: str) -> SceneRecord:
    scene = platform.index.get_scene(scene_id)
    if scene is None:
        raise SceneNotFoundError(scene_id)
    return scene


def find_scene(platform: Platform, name: str) -> SceneRecord | None:
    return platform.index.find_scene_by_name(name)


def ensure_scene(platform: Platform, name: str) -> tuple[SceneRecord, bool]:
    """The scene of that name, created when missing; returns (scene, created)."""
    scene = find_scene(platform, name)
    if scene is not None:
        return scene, False
    try:
        return create_scene(platform, name), True
    except SceneExistsError:  # created concurrently
        scene = find_scene(platform, name)
        assert scene is not None
        return scene, False


def list_scenes(platform: Platform) -> list[SceneRecord]:
    return platform.index.list_scenes()


def delete_scene(platform: Platform, scene_id: str) -> None:
    """Delete a scene with its models and photos. Each model goes all-or-nothing
    (:func:`campata.services.models.delete_model`), then the photos
    (:func:`campata.images.service.delete_scene_images`); the scene graph and row go last, so a
    failure part-way leaves the scene with what is not yet deleted, and repeating the call finishes."""
    from campata.images.service import delete_scene_images

    get_scene(platform, scene_id)
    for model in platform.index.list_models(scene_id, include_hidden=True):
        model_service.delete_model(platform, model.id)
    delete_scene_images(platform, scene_id)
    catalogue.drop_scene(platform.graph, scene_id)
    platform.index.delete_scene(scene_id)
