"""Axis-aligned bounding boxes of IFC elements in the model frame, and their WGS-84 footprints.

Boxes come from ifcopenshell's geometry iterator, with the settings that make a box cheap:
world coordinates (the whole placement chain applied), no opening subtractions (a box does not
change when a window is cut out of a wall, so no boolean operation is needed), no normals, no
welding, no default materials, and the CGAL "simple" kernel, which triangulates extrusions several
times faster than OpenCASCADE. ifcopenshell returns geometry in metres whatever the project
units, so boxes are in model-frame metres.

Graph shape, per element with geometry::

    <element> campata:bboxMinX "1.250000"^^xsd:double ; ... campata:bboxMaxZ ... .
    <element> geo:hasGeometry <element:footprint> .
    <element:footprint> a geo:Geometry ;
        geo:asWKT "<http://www.opengis.net/def/crs/OGC/1.3/CRS84> POLYGON((lon lat, ...))"^^geo:wktLiteral .

The footprint (only for a georeferenced model) is the box's base rectangle in the model's XY
plane taken to WGS-84 through the georeference: four corners, counter-clockwise, closed.
"""

from __future__ import annotations

import multiprocessing
from collections.abc import Callable
from dataclasses import dataclass

import ifcopenshell
import ifcopenshell.geom
import numpy as np

from campata import vocab
from campata.ifc.georef import Georeference, model_to_wgs84
from campata.ifc2rdf.context import RDF_TYPE, GraphContext
from campata.ifc2rdf.ntriples import XSD_DOUBLE, iri, literal

GEOMETRY_LIBRARY = "cgal-simple"

BBOX_PREDICATES = tuple(
    iri(vocab.CAMPATA + f"bbox{side}{axis}") for side in ("Min", "Max") for axis in "XYZ"
)
GEO_HAS_GEOMETRY = iri(vocab.GEO + "hasGeometry")
GEO_AS_WKT = iri(vocab.GEO + "asWKT")
GEO_GEOMETRY = iri(vocab.GEO + "Geometry")
WKT_LITERAL = vocab.GEO + "wktLiteral"


@dataclass(frozen=True)
class ElementBox:
    """Axis-aligned box of one element in the model frame, metres."""

    global_id: str
    ifc_class: str
    name: str | None
    min_xyz: tuple[float, float, float]
    max_xyz: tuple[float, float, float]


def geometry_settings() -> ifcopenshell.geom.settings:
    s = ifcopenshell.geom.settings()
    s.set("use-world-coords", True)
    s.set("disable-opening-subtractions", True)
    s.set("no-normals", True)
    s.set("weld-vertices", False)
    s.set("apply-default-materials", False)
    return s


def element_boxes(
    ifc_file: ifcopenshell.file,
    elements: list[ifcopenshell.entity_instance],
    *,
    threads: int | None = None,
    progress: Callable[[float], None] | None = None,
) -> list[ElementBox]:
    """Bounding boxes of the elements that have a 3D body; elements without one are left out."""
    if not elements:
        return []
    threads = threads or max(1, min(2, multiprocessing.cpu_count()))
    iterator = ifcopenshell.geom.iterator(
        geometry_settings(), ifc_file, threads, geometry_library=GEOMETRY_LIBRARY, include=elements
    )
    if not iterator.initialize():
        return []
    wanted = {e.id(): e for e in elements}
    boxes: dict[int, ElementBox] = {}
    total = len(elements)
    done = 0
    while True:
        shape = iterator.get()
        entity = wanted.get(shape.id)
        verts = np.frombuffer(shape.geometry.verts_buffer, dtype=np.float64)
        if entity is not None and verts.size:
            v = verts.reshape(-1, 3)
            lo = v.min(axis=0)
            hi = v.max(axis=0)
            boxes[shape.id] = ElementBox(
                entity.GlobalId,
                entity.is_a(),
                entity.Name,
                (float(lo[0]), float(lo[1]), float(lo[2])),
                (float(hi[0]), float(hi[1]), float(hi[2])),
            )
        done += 1
        if progress and done % 500 == 0:
            progress(min(1.0, done / total))
        if not iterator.next():
            break
    if progress:
        progress(1.0)
    # Keep the file's element order, so the output is deterministic whatever the thread timing.
    return [boxes[e.id()] for e in elements if e.id() in boxes]


def footprints_crs84(boxes: list[ElementBox], georef: Georeference) -> np.ndarray:
    """(N, 4, 2) lon/lat of each box's base corners, counter-clockwise from (min x, min y)."""
    if not boxes:
        return np.zeros((0, 4, 2))
    lo = np.array([b.min_xyz for b in boxes])
    hi = np.array([b.max_xyz for b in boxes])
    corners = np.stack(
        [
            np.column_stack((lo[:, 0], lo[:, 1], lo[:, 2])),
            np.column_stack((hi[:, 0], lo[:, 1], lo[:, 2])),
            np.column_stack((hi[:, 0], hi[:, 1], lo[:, 2])),
            np.column_stack((lo[:, 0], hi[:, 1], lo[:, 2])),
        ],
        axis=1,
    )
    geo = np.asarray(model_to_wgs84(georef, corners.reshape(-1, 3))).reshape(-1, 4, 3)
    return geo[:, :, [1, 0]]


def footprint_wkt(lonlat: np.ndarray) -> str:
    """GeoSPARQL WKT (CRS84, lon lat) of a 4-corner footprint; a point or line when degenerate."""
    pts = [f"{lon:.9f} {lat:.9f}" for lon, lat in lonlat]
    distinct = list(dict.fromkeys(pts))
    if len(distinct) == 1:
        body = f"POINT({distinct[0]})"
    elif len(distinct) == 2:
        body = f"LINESTRING({distinct[0]}, {distinct[1]})"
    else:
        body = "POLYGON((" + ", ".join(pts + [pts[0]]) + "))"
    return f"<{vocab.CRS84}> {body}"


def write_boxes(ctx: GraphContext, boxes: list[ElementBox], georef: Georeference | None) -> None:
    """Write each box (6 decimals, metres) and, when georeferenced, its WKT footprint."""
    add = ctx.writer.add
    footprints = footprints_crs84(boxes, georef) if georef is not None else None
    for i, box in enumerate(boxes):
        subject = iri(vocab.element_iri(ctx.model_id, box.global_id))
        values = box.min_xyz + box.max_xyz
        for pred, value in zip(BBOX_PREDICATES, values):
            add(subject, pred, literal(f"{value:.6f}", XSD_DOUBLE))
        if footprints is not None:
            geom = iri(vocab.element_iri(ctx.model_id, box.global_id) + ":footprint")
            add(subject, GEO_HAS_GEOMETRY, geom)
            add(geom, RDF_TYPE, GEO_GEOMETRY)
            add(geom, GEO_AS_WKT, literal(footprint_wkt(footprints[i]), WKT_LITERAL))
