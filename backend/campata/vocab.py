"""Namespaces and IRI minting for the knowledge graph, shared by every service.

One named graph per model (its IRI is the model IRI) and one per scene (the scene IRI). Elements are
identified by their IFC GlobalId within their model; images by the SHA-256 of their bytes.

>>> model_iri("0b7c")
'urn:campata:model:0b7c'
>>> element_iri("0b7c", "2O2Fr$t4X7Zf8NOew3FLOH")
'urn:campata:model:0b7c:element:2O2Fr$t4X7Zf8NOew3FLOH'
"""

from __future__ import annotations

from urllib.parse import quote

CAMPATA = "https://w3id.org/campata/ns#"
"""The Campata vocabulary: scenes, models, images, poses, placements (prefix ``campata:``)."""
BOT = "https://w3id.org/bot#"
PROPS = "https://w3id.org/props#"
DOT = "https://w3id.org/dot#"
GEO = "http://www.opengis.net/ont/geosparql#"
SF = "http://www.opengis.net/ont/sf#"
DCTERMS = "http://purl.org/dc/terms/"
PROV = "http://www.w3.org/ns/prov#"
RDF = "http://www.w3.org/1999/02/22-rdf-syntax-ns#"
RDFS = "http://www.w3.org/2000/01/rdf-schema#"
XSD = "http://www.w3.org/2001/XMLSchema#"
QUDT_UNIT = "http://qudt.org/vocab/unit/"
CRS84 = "http://www.opengis.net/def/crs/OGC/1.3/CRS84"

PREFIXES = {
    "campata": CAMPATA,
    "bot": BOT,
    "props": PROPS,
    "dot": DOT,
    "geo": GEO,
    "sf": SF,
    "dcterms": DCTERMS,
    "prov": PROV,
    "rdf": RDF,
    "rdfs": RDFS,
    "xsd": XSD,
    "unit": QUDT_UNIT,
}


def sparql_prefixes() -> str:
    """PREFIX lines for every namespace above, to prepend to internal queries."""
    return "".join(f"PREFIX {p}: <{ns}>\n" for p, ns in PREFIXES.items())


def _safe(part: str) -> str:
    # GlobalIds use the IFC base-64 alphabet (0-9 A-Z a-z _ $); keep them readable, escape the rest.
    return quote(part, safe="_$-.")


def scene_iri(scene_id: str) -> str:
    return f"urn:campata:scene:{_safe(scene_id)}"


def model_iri(model_id: str) -> str:
    return f"urn:campata:model:{_safe(model_id)}"


def element_iri(model_id: str, global_id: str) -> str:
    return f"{model_iri(model_id)}:element:{_safe(global_id)}"


def image_iri(sha256: str) -> str:
    return f"urn:campata:image:{sha256}"


def user_iri(username: str) -> str:
    return f"urn:campata:user:{_safe(username)}"


def inbox_graph_iri() -> str:
    """The named graph of the platform-wide photo inbox: photos that belong to no scene yet (no
    scene given and none near their position), until an inspector moves them into one.

    >>> inbox_graph_iri()
    'urn:campata:inbox'
    """
    return "urn:campata:inbox"

# ---- IFC to RDF (added for the parser service) ---------------------------------------------------
QUDT = "http://qudt.org/schema/qudt/"
"""QUDT schema: ``qudt:unit`` links a property value node to its QUDT unit IRI."""

IFCOWL = {
    "IFC2X3": "https://w3id.org/ifc/IFC2X3_TC1#",
    "IFC4": "https://w3id.org/ifc/IFC4_ADD2_TC1#",
    "IFC4X3_ADD2": "https://w3id.org/ifc/IFC4X3_ADD2#",
}
"""ifcOWL namespace of each supported IFC schema (buildingSMART's persistent w3id.org IRIs)."""


def ifcowl_namespace(schema: str) -> str:
    """ifcOWL namespace for a schema identifier as ifcopenshell reports it (IFC4X3 is ADD2).

    >>> ifcowl_namespace("IFC4X3")
    'https://w3id.org/ifc/IFC4X3_ADD2#'
    """
    key = schema.upper()
    if key.startswith("IFC4X3"):
        key = "IFC4X3_ADD2"
    return IFCOWL.get(key, f"https://w3id.org/ifc/{key}#")
