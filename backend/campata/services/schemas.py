"""Request and response schemas of the scenes, models and jobs API (``SceneCreate``, ``ScenePublic``...).

Built from the index records (:mod:`campata.index`); the routes and the CLI share them.
"""

from __future__ import annotations

import math
from typing import TYPE_CHECKING, Literal

from pydantic import BaseModel, ConfigDict, Field, field_validator

from campata.index import Extent, JobRecord, ModelRecord, NearbyModel, SceneRecord
from campata.names import clean_text

if TYPE_CHECKING:
    from campata.services.scenes import SceneSummary

ModelStatus = Literal["queued", "parsing", "ready", "not_georeferenced", "failed", "deleting"]
JobStatus = Literal["queued", "running", "done", "failed"]


class SceneCreate(BaseModel):
    name: str = Field(min_length=1, max_length=200,
                      description="Scene name, unique in its organisation, e.g. 'Volto Santo'.")
    description: str = Field(default="", max_length=10_000)
    organisation: str | None = Field(
        default=None, max_length=64,
        description="The organisation it belongs to (default: the only one where you are a manager).")

    @field_validator("name")
    @classmethod
    def _name(cls, value: str) -> str:
        value = clean_text(value, "the scene name")
        if not value:
            raise ValueError("the scene name must not be blank")
        return value

    @field_validator("description")
    @classmethod
    def _description(cls, value: str) -> str:
        return clean_text(value, "the description", multiline=True)


FOOTPRINT_DOC = ("The model's outline in its own frame (x, y metres): the rectangle around its element "
                 "boxes, counter-clockwise from the minimum corner; None before its elements are known. "
                 "Through a georeference (model -> ENU -> WGS-84) it is the footprint on the map.")


class SceneModelPublic(BaseModel):
    """A model as the scenes list shows it: enough to draw its footprint on the overview map."""

    model_config = ConfigDict(protected_namespaces=())

    id: str
    name: str
    status: ModelStatus
    extent: ExtentPublic | None = Field(default=None, description="WGS-84 extent; None until georeferenced.")
    footprint_model_m: list[tuple[float, float]] | None = Field(default=None, description=FOOTPRINT_DOC)
    georeference: GeoreferencePublic | None = Field(
        default=None, description="The georeference in force, which takes the outline onto the map.")


class ScenePublic(BaseModel):
    id: str
    name: str
    description: str
    created_at: str
    model_count: int
    organisation: str = Field(description="The organisation the scene belongs to.")
    your_role: str | None = Field(
        default=None, description="The caller's role in that organisation (admin for a platform admin).")
    photo_count: int = Field(default=0, description="Photos in the scene (registered or not; the inbox excluded).")
    registered_photo_count: int = Field(default=0, description="Photos of the scene with a pose in it.")
    first_capture_at: str | None = Field(default=None, description="Earliest capture time of its photos (UTC).")
    latest_capture_at: str | None = Field(
        default=None, description="Latest capture time of its photos (UTC): the date of the latest inspection.")
    extent: ExtentPublic | None = Field(
        default=None, description="WGS-84 extent of its georeferenced models (the union of their extents).")
    models: list[SceneModelPublic] = Field(default=[], description="Its models, oldest first.")

    @classmethod
    def of(cls, scene: SceneRecord, summary: SceneSummary | None = None) -> ScenePublic:
        out = cls(id=scene.id, name=scene.name, description=scene.description,
                  created_at=scene.created_at, model_count=scene.model_count, organisation=scene.organisation)
        if summary is None:
            return out
        return out.model_copy(update=dict(
            photo_count=summary.photo_count, registered_photo_count=summary.registered_photo_count,
            first_capture_at=summary.first_capture_at, latest_capture_at=summary.latest_capture_at,
            extent=_extent(summary.extent),
            models=[SceneModelPublic(id=m.id, name=m.name, status=m.status, extent=_extent(m.extent),
                                     footprint_model_m=summary.footprints.get(m.id),
                                     georeference=_georeference(m.georeference)) for m in summary.models],
        ))


class ScenesPublic(BaseModel):
    data: list[ScenePublic]
    count: int


class GeoreferenceIn(BaseModel):
    """Explicit georeference of a model (the paper's upload metadata): WGS-84 position of the model
    origin, height above mean sea level, azimuth of the model's +Y axis clockwise from true North."""

    latitude_deg: float = Field(ge=-90, le=90)
    longitude_deg: float = Field(ge=-180, le=180)
    altitude_m: float = Field(default=0.0, ge=-12_000, le=100_000)
    azimuth_deg: float = Field(default=0.0, ge=-360, le=360)
    scale: float = Field(default=1.0, gt=0, le=1e6)

    @field_validator("latitude_deg", "longitude_deg", "altitude_m", "azimuth_deg", "scale")
    @classmethod
    def _finite(cls, value: float) -> float:
        if not math.isfinite(value):
            raise ValueError("must be a finite number")
        return value


class GeoreferencePublic(BaseModel):
    latitude_deg: float
    longitude_deg: float
    altitude_m: float
    azimuth_deg: float
    scale: float
    source: str = Field(description="metadata (given by a person), map_conversion or site_reference")
    crs: str | None = None


class ExtentPublic(BaseModel):
    """WGS-84 bounding extent of the model's elements; min_lon > max_lon when it crosses ±180°."""

    min_lat: float
    min_lon: float
    max_lat: float
    max_lon: float


def _georeference(g: dict | None) -> GeoreferencePublic | None:
    if not g:
        return None
    return GeoreferencePublic(
        latitude_deg=g["latitude_deg"], longitude_deg=g["longitude_deg"],
        altitude_m=g.get("altitude_m", 0.0), azimuth_deg=g.get("azimuth_deg", 0.0),
        scale=g.get("scale", 1.0), source=g.get("source", "metadata"), crs=g.get("crs"),
    )


def _extent(extent: Extent | None) -> ExtentPublic | None:
    if extent is None:
        return None
    return ExtentPublic(min_lat=extent.min_lat, min_lon=extent.min_lon, max_lat=extent.max_lat, max_lon=extent.max_lon)


class ModelPublic(BaseModel):
    model_config = ConfigDict(protected_namespaces=())

    id: str
    scene_id: str
    name: str
    filename: str
    sha256: str
    size_bytes: int
    status: ModelStatus
    message: str | None = Field(default=None, description="Why it failed, or what is missing.")
    ifc_schema: str | None = None
    element_count: int | None = None
    triple_count: int | None = None
    georeference: GeoreferencePublic | None = None
    extent: ExtentPublic | None = None
    warnings: list[str] = []
    job_id: str | None = Field(default=None, description="The latest processing job (GET /api/jobs/{id}).")
    footprint_model_m: list[tuple[float, float]] | None = Field(default=None, description=FOOTPRINT_DOC)
    created_at: str
    updated_at: str

    @classmethod
    def of(cls, m: ModelRecord, footprint_model_m: list[tuple[float, float]] | None = None) -> ModelPublic:
        return cls(
            id=m.id, scene_id=m.scene_id, name=m.name, filename=m.filename, sha256=m.sha256,
            size_bytes=m.size_bytes, status=m.status, message=m.message, ifc_schema=m.ifc_schema,
            element_count=m.element_count, triple_count=m.triple_count,
            georeference=_georeference(m.georeference),
            extent=_extent(m.extent),
            warnings=m.warnings, job_id=m.job_id, footprint_model_m=footprint_model_m,
            created_at=m.created_at, updated_at=m.updated_at,
        )


class ModelsPublic(BaseModel):
    data: list[ModelPublic]
    count: int


class ModelUpdate(BaseModel):
    """Fields a PATCH may change. A new georeference re-runs the georeference-dependent work
    (extent, GeoSPARQL footprints, index) as a job."""

    name: str | None = Field(default=None, min_length=1, max_length=200)
    georeference: GeoreferenceIn | None = None

    @field_validator("name")
    @classmethod
    def _name(cls, value: str | None) -> str | None:
        if value is None:
            return None
        value = clean_text(value, "the model name")
        if not value:
            raise ValueError("the model name must not be blank")
        return value


class NearbyModelPublic(BaseModel):
    model_config = ConfigDict(protected_namespaces=())

    model: ModelPublic
    distance_m: float = Field(description="Geodesic distance from the point to the model's extent; 0 inside.")

    @classmethod
    def of(cls, n: NearbyModel) -> NearbyModelPublic:
        return cls(model=ModelPublic.of(n.model), distance_m=round(n.distance_m, 3))


class NearbyModelsPublic(BaseModel):
    data: list[NearbyModelPublic]
    count: int
    radius_m: float


class JobPublic(BaseModel):
    id: str
    kind: str
    model_id: str | None
    status: JobStatus
    stage: str
    percent: float
    message: str | None
    created_at: str
    started_at: str | None
    finished_at: str | None
    updated_at: str

    @classmethod
    def of(cls, job: JobRecord) -> JobPublic:
        return cls(id=job.id, kind=job.kind, model_id=job.model_id, status=job.status, stage=job.stage,
                   percent=round(job.percent, 1), message=job.message, created_at=job.created_at,
                   started_at=job.started_at, finished_at=job.finished_at, updated_at=job.updated_at)


class ModelUploadPublic(ModelPublic):
    """The answer to an upload: the model, and whether this request created it."""

    created: bool = Field(description="False when the scene already held a model with the same SHA-256.")


# ---- elements (picking) ---------------------------------------------------------------------------

Scalar = str | int | float | bool


class PropertyValuePublic(BaseModel):
    value: Scalar | list[Scalar] = Field(description="In SI units (angles in degrees); a list for "
                                                     "enumerated, list and bounded values.")
    unit: str | None = Field(default=None, description="The unit's symbol, e.g. 'm', 'm²'.")
    unit_iri: str | None = Field(default=None, description="The QUDT unit, e.g. http://qudt.org/vocab/unit/M.")


class ZoneRefPublic(BaseModel):
    """A spatial zone: site, facility (bridge, building), facility part or storey, space."""

    global_id: str
    ifc_class: str
    name: str | None = None


class MaterialPublic(BaseModel):
    name: str | None = None
    category: str | None = None


class ElementBoxPublic(BaseModel):
    """Axis-aligned box of the element in the model frame (IFC project axes, z up), metres."""

    min_xyz: tuple[float, float, float]
    max_xyz: tuple[float, float, float]


class ElementPublic(BaseModel):
    """An element (or zone) of a model as the knowledge graph describes it."""

    model_config = ConfigDict(protected_namespaces=())

    model_id: str
    global_id: str
    ifc_class: str = Field(description="The IFC entity, e.g. IfcColumn.")
    name: str | None = None
    description: str | None = None
    object_type: str | None = Field(default=None, description="IfcObject.ObjectType, e.g. a user-defined type.")
    tag: str | None = Field(default=None, description="IfcElement.Tag: the element's code on drawings and on site.")
    container: ZoneRefPublic | None = Field(default=None, description="The zone that holds the element.")
    container_path: list[ZoneRefPublic] = Field(
        default=[], description="The zones around the element, from the outermost (the site) to its container.")
    materials: list[MaterialPublic] = []
    property_sets: dict[str, dict[str, PropertyValuePublic]] = Field(
        default={}, description="Property and quantity sets by name, each property name -> value; the "
                                "sets of the element's type are included unless the element overrides them.")
    box: ElementBoxPublic | None = None
