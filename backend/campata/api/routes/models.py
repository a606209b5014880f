"""Models: nearby search (the field's "which models are near me?"), read, download the IFC file,
read one element (picking), change name or georeference, delete."""

from __future__ import annotations

from typing import Annotated
from urllib.parse import quote

from fastapi import APIRouter, Path, Query, Request, Response, status
from fastapi.responses import StreamingResponse

from campata.api.deps import InspectorUser, PlatformDep, ViewerUser, model_access
from campata.api.encoding import negotiated_file
from campata.auth.roles import Role
from campata.services import access
from campata.services import elements as element_service
from campata.services import models as model_service
from campata.services.elements import GLOBAL_ID_PATTERN
from campata.services.schemas import (
    ElementPublic,
    JobPublic,
    ModelPublic,
    ModelUpdate,
    NearbyModelPublic,
    NearbyModelsPublic,
)

router = APIRouter(prefix="/api/models", tags=["models"])

S_MAX_M = 200.0
"""The paper's proximity range S_max (Section 4): models within 200 m are shown."""


@router.get("/nearby")
def read_nearby_models(
    platform: PlatformDep,
    user: ViewerUser,
    lat: Annotated[float, Query(ge=-90, le=90, description="Latitude of the point, degrees WGS-84.")],
    lon: Annotated[float, Query(ge=-180, le=180, description="Longitude of the point, degrees WGS-84.")],
    radius_m: Annotated[float, Query(gt=0, le=100_000, description="Search radius in metres.")] = S_MAX_M,
    limit: Annotated[int, Query(ge=1, le=1000)] = 100,
) -> NearbyModelsPublic:
    """Models whose WGS-84 extent lies within ``radius_m`` of the point, across the scenes the caller
    reads, nearest first, each with the geodesic distance from the point to its extent (0 inside)."""
    found = model_service.nearby_models(platform, lat, lon, radius_m, limit, access.readable_scene_ids(platform, user))
    return NearbyModelsPublic(data=[NearbyModelPublic.of(n) for n in found], count=len(found), radius_m=radius_m)


@router.get("/{model_id}")
def read_model(model_id: str, platform: PlatformDep, user: ViewerUser) -> ModelPublic:
    model = access.model_for(platform, user, model_id)
    return ModelPublic.of(model, model_service.model_footprints(platform, [model]).get(model.id))


@router.get("/{model_id}/ifc", response_class=StreamingResponse,
            responses={200: {"content": {"application/x-step": {}},
                             "description": "The IFC file as uploaded, gzip-compressed when the request accepts it."},
                       304: {"description": "The file named by If-None-Match (its SHA-256) is current."}})
def read_model_ifc(model_id: str, request: Request, platform: PlatformDep, user: ViewerUser) -> Response:
    """Download the model's IFC file, streamed, under its original file name.

    Compressed on the fly (``Content-Encoding: gzip``) when the request accepts gzip; the entity
    tag is the file's SHA-256 (weak for the compressed form), and ``If-None-Match`` with it
    answers 304."""
    model = access.model_for(platform, user, model_id)
    ascii_name = model.filename.encode("ascii", "replace").decode().replace("?", "_").replace('"', "_")
    disposition = f"attachment; filename=\"{ascii_name}\"; filename*=UTF-8''{quote(model.filename)}"

    def open_chunks():
        _, stream, _ = model_service.open_source(platform, model_id)
        return model_service.iter_stream(stream)

    return negotiated_file(request, open_chunks, etag=f'"{model.sha256}"', size_bytes=model.size_bytes,
                           media_type=model_service.IFC_MEDIA_TYPE, headers={"Content-Disposition": disposition})


@router.get("/{model_id}/elements/{global_id}")
def read_element(
    model_id: str,
    global_id: Annotated[str, Path(pattern=GLOBAL_ID_PATTERN,
                                   description="The element's IFC GlobalId: 22 characters of 0-9, A-Z, a-z, _ and $.")],
    platform: PlatformDep,
    user: ViewerUser,
) -> ElementPublic:
    """One element of the model, as a picked element is shown: IFC class, name, description, tag,
    the zones that hold it, materials, property and quantity sets (values in SI units, with their
    units) from the knowledge graph, and its box in the model frame from the index."""
    access.model_for(platform, user, model_id)
    return element_service.get_element(platform, model_id, global_id)


class ModelUpdatedPublic(ModelPublic):
    job: JobPublic | None = None


@router.patch("/{model_id}", dependencies=[model_access(Role.INSPECTOR)], responses={202: {"model": ModelUpdatedPublic,
                                               "description": "A new georeference: re-processing queued."}})
def update_model(model_id: str, body: ModelUpdate, response: Response, platform: PlatformDep,
                 user: InspectorUser) -> ModelUpdatedPublic:
    """Rename the model and/or set its georeference (for a model without one, or to override it).
    A new georeference re-runs the georeference-dependent work as a job (202)."""
    georef = None
    if body.georeference is not None:
        g = body.georeference
        georef = model_service.explicit_georeference(g.latitude_deg, g.longitude_deg, g.altitude_m,
                                                     g.azimuth_deg, g.scale)
    model, job = model_service.update_model(platform, model_id, name=body.name, georeference=georef)
    if job is not None:
        response.status_code = status.HTTP_202_ACCEPTED
    footprint = model_service.model_footprints(platform, [model]).get(model.id)
    return ModelUpdatedPublic(**ModelPublic.of(model, footprint).model_dump(), job=JobPublic.of(job) if job else None)


@router.delete("/{model_id}", status_code=status.HTTP_204_NO_CONTENT)
def delete_model(model_id: str, platform: PlatformDep, user: InspectorUser) -> Response:
    """Delete the model: its graph, its files and its index entries go together, or nothing goes."""
    access.check_model(platform, user, model_id, Role.INSPECTOR)
    model_service.delete_model(platform, model_id)
    return Response(status_code=status.HTTP_204_NO_CONTENT)
