"""Materials of IFC elements (IfcRelAssociatesMaterial) in the graph.

Shape::

    <element> campata:hasMaterial <urn:campata:model:M:material:<step id>> .
    <material> rdf:type campata:Material ; rdfs:label "Concrete C35/45" ;
               campata:materialCategory "concrete" .

Layer sets, profile sets, constituent sets and lists (and their usages) resolve to the IfcMaterial
entities they are made of, each linked once. A material given to a type applies to its occurrences
unless the occurrence has its own (IFC occurrence-overrides-type rule).
"""

from __future__ import annotations

import ifcopenshell

from campata import vocab
from campata.ifc2rdf.context import RDF_TYPE, RDFS_LABEL, GraphContext
from campata.ifc2rdf.ntriples import iri, literal

HAS_MATERIAL = iri(vocab.CAMPATA + "hasMaterial")
MATERIAL = iri(vocab.CAMPATA + "Material")
MATERIAL_CATEGORY = iri(vocab.CAMPATA + "materialCategory")


def _materials_of(select) -> list[ifcopenshell.entity_instance]:
    """The IfcMaterial entities behind a material select (set, usage, list or material)."""
    if select is None:
        return []
    if select.is_a("IfcMaterial"):
        return [select]
    if select.is_a("IfcMaterialLayerSetUsage"):
        return _materials_of(select.ForLayerSet)
    if select.is_a("IfcMaterialProfileSetUsage"):
        return _materials_of(select.ForProfileSet)
    if select.is_a("IfcMaterialLayerSet"):
        return [m for layer in select.MaterialLayers or () for m in _materials_of(layer)]
    if select.is_a("IfcMaterialLayer") or select.is_a("IfcMaterialProfile") or select.is_a(
        "IfcMaterialConstituent"
    ):
        return _materials_of(select.Material)
    if select.is_a("IfcMaterialProfileSet"):
        return [m for p in select.MaterialProfiles or () for m in _materials_of(p)]
    if select.is_a("IfcMaterialConstituentSet"):
        return [m for c in select.MaterialConstituents or () for m in _materials_of(c)]
    if select.is_a("IfcMaterialList"):
        return list(select.Materials or ())
    return []


def write_materials(ctx: GraphContext, element_ids: set[int]) -> int:
    """Write materials and their links to elements; returns the number of links."""
    f = ctx.ifc_file
    add = ctx.writer.add
    base = vocab.model_iri(ctx.model_id) + ":material:"
    written: dict[int, str] = {}

    def material_term(material) -> str:
        term = written.get(material.id())
        if term is None:
            term = iri(base + str(material.id()))
            written[material.id()] = term
            add(term, RDF_TYPE, MATERIAL)
            if material.Name:
                add(term, RDFS_LABEL, literal(material.Name))
            category = getattr(material, "Category", None)
            if category:
                add(term, MATERIAL_CATEGORY, literal(category))
        return term

    type_members: dict[int, list] = {}
    for rel in f.by_type("IfcRelDefinesByType"):
        type_members[rel.RelatingType.id()] = list(rel.RelatedObjects or ())
    direct: dict[int, list[str]] = {}
    from_type: dict[int, list[str]] = {}
    for rel in f.by_type("IfcRelAssociatesMaterial"):
        terms = []
        for m in _materials_of(rel.RelatingMaterial):
            t = material_term(m)
            if t not in terms:
                terms.append(t)
        if not terms:
            continue
        for obj in rel.RelatedObjects or ():
            if obj.id() in element_ids:
                direct.setdefault(obj.id(), []).extend(terms)
            elif obj.is_a("IfcTypeObject"):
                for occ in type_members.get(obj.id(), ()):
                    if occ.id() in element_ids:
                        from_type.setdefault(occ.id(), []).extend(terms)
    links = 0
    by_id = {**from_type, **direct}
    for entity_id, terms in by_id.items():
        subject = ctx.term(f.by_id(entity_id))
        for t in dict.fromkeys(terms):
            add(subject, HAS_MATERIAL, t)
            links += 1
    return links
