"""Scene and model metadata in the knowledge graph: the source of truth of the catalogue.

Each scene has one named graph (IRI :func:`campata.vocab.scene_iri`) holding the scene itself and
the catalogue entry of each of its models (name, file, hash, status, schema, counts, georeference,
WGS-84 extent as a GeoSPARQL WKT polygon in CRS84). The model's own content (elements, properties,
boxes) lives in the model's named graph, written by the IFC converter. The SQLite index mirrors
this catalogue and can be rebuilt from it (:mod:`campata.services.rebuild`).

Terms are serialised with pyoxigraph (N-Triples syntax), so literals are escaped by the library.
"""

from __future__ import annotations

import json
from typing import Any

from urllib.parse import unquote

from campata import vocab
from campata.auth.schema import DEFAULT_ORGANISATION
from campata.index import Extent, ModelRecord, SceneRecord
from campata.terms import date_time as _datetime
from campata.terms import double as _double
from campata.terms import integer as _int
from campata.terms import iri as _iri
from campata.terms import string as _str
from campata.terms import typed
from campata.stores.graph.base import GraphStore

C = vocab.CAMPATA


def georef_iri(model_id: str) -> str:
    return vocab.model_iri(model_id) + ":georeference"


def explicit_georef_iri(model_id: str) -> str:
    return vocab.model_iri(model_id) + ":explicit-georeference"


def extent_iri(model_id: str) -> str:
    return vocab.model_iri(model_id) + ":extent"


def extent_wkt(extent: Extent) -> str:
    """The extent as a CRS84 polygon (longitude first), split at the antimeridian when it crosses it.

    >>> extent_wkt(Extent(40.0, 14.0, 40.5, 14.5))
    '<http://www.opengis.net/def/crs/OGC/1.3/CRS84> POLYGON((14.0 40.0, 14.5 40.0, 14.5 40.5, 14.0 40.5, 14.0 40.0))'
    """

    def ring(lo_lon: float, hi_lon: float) -> str:
        a, b = extent.min_lat, extent.max_lat
        return f"(({lo_lon!r} {a!r}, {hi_lon!r} {a!r}, {hi_lon!r} {b!r}, {lo_lon!r} {b!r}, {lo_lon!r} {a!r}))"

    if extent.min_lon <= extent.max_lon:
        return f"<{vocab.CRS84}> POLYGON{ring(extent.min_lon, extent.max_lon)}"
    return f"<{vocab.CRS84}> MULTIPOLYGON({ring(extent.min_lon, 180.0)}, {ring(-180.0, extent.max_lon)})"


def scene_triples(scene: SceneRecord) -> list[str]:
    s = _iri(vocab.scene_iri(scene.id))
    return [
        f"{s} <{vocab.RDF}type> <{C}Scene> .",
        f"{s} <{vocab.DCTERMS}identifier> {_str(scene.id)} .",
        f"{s} <{vocab.RDFS}label> {_str(scene.name)} .",
        f"{s} <{vocab.DCTERMS}description> {_str(scene.description)} .",
        f"{s} <{vocab.DCTERMS}created> {_datetime(scene.created_at)} .",
        f"{s} <{C}organisation> {_iri(vocab.organisation_iri(scene.organisation))} .",
    ]


def _georef_triples(node: str, georef: dict[str, Any]) -> list[str]:
    out = [
        f"{node} <{vocab.RDF}type> <{C}Georeference> .",
        f"{node} <{C}latitude> {_double(georef['latitude_deg'])} .",
        f"{node} <{C}longitude> {_double(georef['longitude_deg'])} .",
        f"{node} <{C}altitude> {_double(georef.get('altitude_m', 0.0))} .",
        f"{node} <{C}azimuth> {_double(georef.get('azimuth_deg', 0.0))} .",
        f"{node} <{C}scale> {_double(georef.get('scale', 1.0))} .",
        f"{node} <{C}georeferenceSource> {_str(georef.get('source', 'metadata'))} .",
        f"{node} <{C}georeferenceJson> {_str(json.dumps(georef, sort_keys=True))} .",
    ]
    if georef.get("crs"):
        out.append(f"{node} <{C}crs> {_str(georef['crs'])} .")
    return out


def model_triples(model: ModelRecord, source_url: str) -> list[str]:
    """Catalogue triples of one model (all in its scene's graph)."""
    m = _iri(vocab.model_iri(model.id))
    s = _iri(vocab.scene_iri(model.scene_id))
    out = [
        f"{s} <{C}hasModel> {m} .",
        f"{m} <{vocab.RDF}type> <{C}Model> .",
        f"{m} <{vocab.DCTERMS}identifier> {_str(model.id)} .",
        f"{m} <{C}inScene> {s} .",
        f"{m} <{vocab.RDFS}label> {_str(model.name)} .",
        f"{m} <{C}fileName> {_str(model.filename)} .",
        f"{m} <{C}sha256> {_str(model.sha256)} .",
        f"{m} <{C}byteSize> {_int(model.size_bytes)} .",
        f"{m} <{C}lakeKey> {_str(model.source_key)} .",
        f"{m} <{C}sourceFile> {_iri(source_url)} .",
        f"{m} <{C}status> {_str(model.status)} .",
        f"{m} <{vocab.DCTERMS}created> {_datetime(model.created_at)} .",
        f"{m} <{vocab.DCTERMS}modified> {_datetime(model.updated_at)} .",
        f"{m} <{C}warningsJson> {_str(json.dumps(model.warnings))} .",
    ]
    if model.message:
        out.append(f"{m} <{C}statusMessage> {_str(model.message)} .")
    if model.ifc_schema:
        out.append(f"{m} <{C}ifcSchema> {_str(model.ifc_schema)} .")
    if model.element_count is not None:
        out.append(f"{m} <{C}elementCount> {_int(model.element_count)} .")
    if model.triple_count is not None:
        out.append(f"{m} <{C}tripleCount> {_int(model.triple_count)} .")
    if model.boxes_key:
        out.append(f"{m} <{C}elementBoxesKey> {_str(model.boxes_key)} .")
    if model.georeference:
        g = _iri(georef_iri(model.id))
        out.append(f"{m} <{C}georeference> {g} .")
        out.extend(_georef_triples(g, model.georeference))
    if model.explicit_georeference:
        g = _iri(explicit_georef_iri(model.id))
        out.append(f"{m} <{C}explicitGeoreference> {g} .")
        out.extend(_georef_triples(g, model.explicit_georeference))
    if model.extent:
        e = _iri(extent_iri(model.id))
        wkt = typed(extent_wkt(model.extent), vocab.GEO + "wktLiteral")
        out += [
            f"{m} <{vocab.GEO}hasBoundingBox> {e} .",
            f"{e} <{vocab.RDF}type> <{vocab.GEO}Geometry> .",
            f"{e} <{vocab.GEO}asWKT> {wkt} .",
            f"{e} <{C}minLatitude> {_double(model.extent.min_lat)} .",
            f"{e} <{C}minLongitude> {_double(model.extent.min_lon)} .",
            f"{e} <{C}maxLatitude> {_double(model.extent.max_lat)} .",
            f"{e} <{C}maxLongitude> {_double(model.extent.max_lon)} .",
        ]
    return out


def _delete_model_ops(scene_graph: str, model_id: str) -> list[str]:
    m = _iri(vocab.model_iri(model_id))
    ops = [f"DELETE WHERE {{ GRAPH {scene_graph} {{ {m} ?p ?o }} }}",
           f"DELETE WHERE {{ GRAPH {scene_graph} {{ ?s <{C}hasModel> {m} }} }}"]
    for node in (georef_iri(model_id), explicit_georef_iri(model_id), extent_iri(model_id)):
        ops.append(f"DELETE WHERE {{ GRAPH {scene_graph} {{ {_iri(node)} ?p ?o }} }}")
    return ops


def insert_scene(graph: GraphStore, scene: SceneRecord) -> None:
    g = _iri(vocab.scene_iri(scene.id))
    graph.update(f"INSERT DATA {{ GRAPH {g} {{\n" + "\n".join(scene_triples(scene)) + "\n} }")


def drop_scene(graph: GraphStore, scene_id: str) -> None:
    graph.drop_graph(vocab.scene_iri(scene_id))


def write_model(graph: GraphStore, model: ModelRecord, source_url: str) -> None:
    """Replace the catalogue entry of a model in its scene graph (one update request: atomic)."""
    g = _iri(vocab.scene_iri(model.scene_id))
    ops = _delete_model_ops(g, model.id)
    ops.append(f"INSERT DATA {{ GRAPH {g} {{\n" + "\n".join(model_triples(model, source_url)) + "\n} }")
    graph.update(" ;\n".join(ops))


def remove_model(graph: GraphStore, scene_id: str, model_id: str) -> None:
    """Remove the catalogue entry of a model from its scene graph (one update request: atomic)."""
    graph.update(" ;\n".join(_delete_model_ops(_iri(vocab.scene_iri(scene_id)), model_id)))


# ---- reading back (the index rebuild) ------------------------------------------------------------


def _time(value: object) -> str:
    """An xsd:dateTime read back, in the index's form (UTC, milliseconds, ``Z``): stores may give
    the canonical lexical form, which drops trailing zeros of the fraction.

    >>> _time("2026-12-14T17:00:27.92Z")
    '2026-12-14T17:00:27.920Z'
    """
    from datetime import UTC, datetime

    text = str(value).replace("Z", "+00:00")
    moment = datetime.fromisoformat(text)
    if moment.tzinfo is None:
        moment = moment.replace(tzinfo=UTC)
    return moment.astimezone(UTC).isoformat(timespec="milliseconds").replace("+00:00", "Z")


_P = vocab.sparql_prefixes()


_ORGANISATION_PREFIX = vocab.organisation_iri("")


def read_scenes(graph: GraphStore) -> list[SceneRecord]:
    """Every scene of the graph store. A scene graph written before organisations (no
    ``campata:organisation``) belongs to the default organisation."""
    rows = graph.select(
        _P + "SELECT ?id ?name ?description ?created ?organisation WHERE { GRAPH ?g { ?s a campata:Scene ;"
        " dcterms:identifier ?id ; rdfs:label ?name ; dcterms:created ?created ."
        " OPTIONAL { ?s dcterms:description ?description } OPTIONAL { ?s campata:organisation ?organisation } } }"
    )
    out = []
    for r in rows:
        organisation = str(r.get("organisation") or "")
        organisation = (organisation[len(_ORGANISATION_PREFIX):] if organisation.startswith(_ORGANISATION_PREFIX)
                        else DEFAULT_ORGANISATION)
        out.append(SceneRecord(id=str(r["id"]), name=str(r["name"]), description=str(r.get("description") or ""),
                               created_at=_time(r["created"]), organisation=unquote(organisation)))
    return out


def read_models(graph: GraphStore, scene_id: str) -> list[ModelRecord]:
    g = _iri(vocab.scene_iri(scene_id))
    rows = graph.select(
        _P + "SELECT ?m ?id ?name ?file ?sha ?size ?key ?status ?msg ?schema ?elements ?triples ?boxes"
        " ?created ?modified ?warnings ?gj ?ej ?minlat ?minlon ?maxlat ?maxlon"
        f" WHERE {{ GRAPH {g} {{ ?m a campata:Model ; dcterms:identifier ?id ; rdfs:label ?name ;"
        " campata:fileName ?file ; campata:sha256 ?sha ; campata:byteSize ?size ; campata:lakeKey ?key ;"
        " campata:status ?status ; dcterms:created ?created ; dcterms:modified ?modified ."
        " OPTIONAL { ?m campata:warningsJson ?warnings }"
        " OPTIONAL { ?m campata:statusMessage ?msg } OPTIONAL { ?m campata:ifcSchema ?schema }"
        " OPTIONAL { ?m campata:elementCount ?elements } OPTIONAL { ?m campata:tripleCount ?triples }"
        " OPTIONAL { ?m campata:elementBoxesKey ?boxes }"
        " OPTIONAL { ?m campata:georeference/campata:georeferenceJson ?gj }"
        " OPTIONAL { ?m campata:explicitGeoreference/campata:georeferenceJson ?ej }"
        " OPTIONAL { ?m geo:hasBoundingBox ?e . ?e campata:minLatitude ?minlat ; campata:minLongitude ?minlon ;"
        " campata:maxLatitude ?maxlat ; campata:maxLongitude ?maxlon } } }"
    )
    out = []
    for r in rows:
        extent = None
        if r.get("minlat") is not None:
            extent = Extent(float(r["minlat"]), float(r["minlon"]), float(r["maxlat"]), float(r["maxlon"]))
        out.append(ModelRecord(
            id=str(r["id"]), scene_id=scene_id, name=str(r["name"]), filename=str(r["file"]),
            sha256=str(r["sha"]), size_bytes=int(r["size"]), source_key=str(r["key"]),
            status=str(r["status"]), message=r.get("msg"), ifc_schema=r.get("schema"),
            element_count=int(r["elements"]) if r.get("elements") is not None else None,
            triple_count=int(r["triples"]) if r.get("triples") is not None else None,
            georeference=json.loads(r["gj"]) if r.get("gj") else None,
            explicit_georeference=json.loads(r["ej"]) if r.get("ej") else None,
            extent=extent, boxes_key=r.get("boxes"),
            warnings=json.loads(r["warnings"]) if r.get("warnings") else [],
            created_at=_time(r["created"]), updated_at=_time(r["modified"]),
        ))
    return out
