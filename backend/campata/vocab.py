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
OPM = "https://w3id.org/opm#"
"""Ontology for Property Management: ``opm:Property`` types the property nodes (IFCtoLBD level 2)."""
SCHEMA = "http://schema.org/"
"""schema.org: ``schema:value`` holds a property node's value, as IFCtoLBD writes it."""
SMLS = "https://w3id.org/def/smls-owl#"
"""SMLS: ``smls:unit`` gives a property node's QUDT unit, as IFCtoLBD writes it."""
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
    "opm": OPM,
    "schema": SCHEMA,
    "smls": SMLS,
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


def organisation_iri(organisation: str) -> str:
    """The organisation a scene belongs to (``campata:organisation`` of the scene).

    >>> organisation_iri("anas")
    'urn:campata:organisation:anas'
    """
    return f"urn:campata:organisation:{_safe(organisation)}"


def model_iri(model_id: str) -> str:
    return f"urn:campata:model:{_safe(model_id)}"


def model_georeference_iri(model_id: str) -> str:
    """The named graph of a model's georeference revisions (kept apart from the model graph, which a
    re-conversion replaces).

    >>> model_georeference_iri("m1")
    'urn:campata:model:m1:georeference'
    """
    return model_iri(model_id) + GEOREFERENCE_GRAPH_SUFFIX


GEOREFERENCE_GRAPH_SUFFIX = ":georeference"
"""A model's georeference revisions graph is its model graph's IRI with this appended."""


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

IFCOWL_BASE = "https://standards.buildingsmart.org/IFC/DEV/"
"""Where buildingSMART publishes the ifcOWL ontologies: every ifcOWL class IRI starts with it."""

IFCOWL = {
    "IFC2X3": IFCOWL_BASE + "IFC2x3/TC1/OWL#",
    "IFC4": IFCOWL_BASE + "IFC4/ADD2_TC1/OWL#",
    "IFC4X3": IFCOWL_BASE + "IFC4_3/RC1/OWL#",
}
"""ifcOWL namespace of each IFC schema family, exactly as buildingSMART publishes it.

Sources: buildingSMART's ifcOWL page (technical.buildingsmart.org, "ifcOWL") names the IFC-to-RDF
converter (github.com/pipauwel/IFCtoRDF) as the reference implementation, and its maintainer states
that "https://standards.buildingsmart.org/IFC/DEV/IFC4/ADD2_TC1/OWL/index.html and similar" is the
single correct location (buildingsmart-community/ifcOWL issue 4, 2019). That converter
(``be.ugent.IfcSpfReader.setup``) forms the namespace as ``IFC/DEV/<release path>/OWL`` + ``#``:
``IFC2x3/TC1`` for IFC2X3 files, ``IFC4/ADD2_TC1`` for IFC4 (ADD2 TC1 is IFC 4.0.2.1, the
ISO 16739-1:2018 release) and ``IFC4_3/RC1`` for every IFC4X3 file. buildingSMART has published no
ifcOWL for the final IFC 4.3 (ADD2) release (IFC4.x-development issue 782 asks for it, still open), so
IFC4X3 models take the one IFC 4.3 ifcOWL namespace published under ``IFC/DEV``, the one IFCtoRDF
and IFCtoLBD write too; the exact schema stays in ``campata:ifcSchema``."""


def ifcowl_namespace(schema: str) -> str:
    """ifcOWL namespace for a schema identifier as ifcopenshell reports it.

    >>> ifcowl_namespace("IFC2X3")
    'https://standards.buildingsmart.org/IFC/DEV/IFC2x3/TC1/OWL#'
    >>> ifcowl_namespace("IFC4")
    'https://standards.buildingsmart.org/IFC/DEV/IFC4/ADD2_TC1/OWL#'
    >>> ifcowl_namespace("IFC4X3_ADD2")
    'https://standards.buildingsmart.org/IFC/DEV/IFC4_3/RC1/OWL#'
    """
    key = schema.upper()
    for family in ("IFC4X3", "IFC4", "IFC2X3"):
        if key.startswith(family):
            return IFCOWL[family]
    raise ValueError(f"no ifcOWL namespace for the IFC schema {schema!r} (IFC2X3, IFC4 or IFC4X3 expected)")
