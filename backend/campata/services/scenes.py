"""Scenes use cases: create, list, read, delete (with every model in the scene).

A scene is one named graph (its IRI is :func:`campata.vocab.scene_iri`) holding the scene and the
catalogue entries of its models; the index keeps a derived copy for fast listing.
"""

from __future__ import annotations

import uuid
from collections.abc import Iterable
from dataclasses import dataclass, field
from datetime import UTC, datetime
from typing import TYPE_CHECKING

from campata.auth.schema import DEFAULT_ORGANISATION
from campata.index import DuplicateSceneNameError, Extent, ModelBrief, SceneRecord, utc_now
from campata.index.spatial import union_extent
from campata.services import catalogue
from campata.services import images as image_service
from campata.services import models as model_service
from campata.services.errors import SceneExistsError, SceneNotFoundError

if TYPE_CHECKING:
    from campata.platform import Platform


def create_scene(platform: Platform, name: str, description: str = "",
                 organisation: str = DEFAULT_ORGANISATION) -> SceneRecord:
    """Create a scene in ``organisation``. Names are unique in an organisation regardless of case
    (409 otherwise). The index row claims the name first, then the scene graph is written; a failure
    of the graph removes the row."""
    scene = SceneRecord(id=uuid.uuid4().hex, name=name.strip(), description=description, created_at=utc_now(),
                        organisation=organisation)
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


def find_scene(platform: Platform, name: str, organisation: str = DEFAULT_ORGANISATION) -> SceneRecord | None:
    return platform.index.find_scene_by_name(name, organisation)


def ensure_scene(platform: Platform, name: str, organisation: str = DEFAULT_ORGANISATION) -> tuple[SceneRecord, bool]:
    """The scene of that name in ``organisation``, created when missing; returns (scene, created)."""
    scene = find_scene(platform, name, organisation)
    if scene is not None:
        return scene, False
    try:
        return create_scene(platform, name, organisation=organisation), True
    except SceneExistsError:  # created concurrently
        scene = find_scene(platform, name, organisation)
        assert scene is not None
        return scene, False


def list_scenes(platform: Platform, organisations: Iterable[str] | None = None) -> list[SceneRecord]:
    """Every scene, oldest first (only those of ``organisations`` when given)."""
    return platform.index.list_scenes(organisations)


@dataclass(frozen=True)
class SceneSummary:
    """What the scenes list shows of a scene beyond its record: its photos and its models' extents."""

    photo_count: int = 0
    registered_photo_count: int = 0
    first_capture_at: str | None = None
    latest_capture_at: str | None = None
    """The latest capture time of its photos (UTC): the date of the latest inspection."""
    extent: Extent | None = None
    """The union of its models' WGS-84 extents."""
    models: list[ModelBrief] = field(default_factory=list)
    footprints: dict[str, list[tuple[float, float]] | None] = field(default_factory=dict)
    """Each model's outline in its own frame (:func:`campata.services.models.model_footprints`)."""


def _utc(epoch: float | None) -> str | None:
    if epoch is None:
        return None
    return datetime.fromtimestamp(epoch, UTC).isoformat(timespec="milliseconds").replace("+00:00", "Z")


def scene_summaries(platform: Platform, scene_id: str | None = None) -> dict[str, SceneSummary]:
    """Summaries of every scene (or of one), in a fixed number of index queries whatever the number
    of scenes: the models in one, the photo counts and capture times in one grouped query, the
    models' outlines in one grouped query per 500 models not seen before."""
    models: dict[str, list[ModelBrief]] = {}
    for model in platform.index.list_model_briefs(scene_id):
        models.setdefault(model.scene_id, []).append(model)
    stats = image_service.image_store(platform).scene_photo_stats(scene_id)
    footprints = model_service.model_footprints(platform, [m for ms in models.values() for m in ms])
    out = {}
    for sid in set(models) | set(stats):
        ms = models.get(sid, [])
        st = stats.get(sid)
        extent = union_extent([m.extent.as_tuple() for m in ms if m.extent is not None])
        out[sid] = SceneSummary(
            photo_count=st.count if st else 0, registered_photo_count=st.registered if st else 0,
            first_capture_at=_utc(st.first_epoch) if st else None,
            latest_capture_at=_utc(st.latest_epoch) if st else None,
            extent=Extent(*extent) if extent else None, models=ms,
            footprints={m.id: footprints.get(m.id) for m in ms},
        )
    return out


def delete_scene(platform: Platform, scene_id: str) -> None:
    """Delete a scene with its models and photos. Each model goes all-or-nothing
    (:func:`campata.services.models.delete_model`), then the photos
    (:func:`campata.services.images.delete_scene_images`); the scene graph and row go last, so a
    failure part-way leaves the scene with what is not yet deleted, and repeating the call finishes."""
    get_scene(platform, scene_id)
    for model in platform.index.list_models(scene_id, include_hidden=True):
        model_service.delete_model(platform, model.id)
    image_service.delete_scene_images(platform, scene_id)
    catalogue.drop_scene(platform.graph, scene_id)
    platform.index.delete_scene(scene_id)
