"""Property sets and quantity sets of IFC elements as PROPS-style value nodes.

Shape (one value node per property of a property set, shared by every element the set is
assigned to)::

    <element> props:fireRating <urn:campata:model:M:pset:<pset GlobalId>:FireRating> .
    <node> rdf:value "REI 120" .                              # typed literal, SI units
    <node> qudt:unit <http://qudt.org/vocab/unit/M> .        # when the measure has a unit
    <node> campata:propertySet "Pset_ColumnCommon" .
    <node> campata:propertyName "FireRating" .

The predicate is ``props:`` + the property name in lowerCamelCase (the PROPS convention:
"IsExternal" -> props:isExternal, "Bearing Type" -> props:bearingType). Values are typed from their
IFC measure: lengths, areas, volumes, masses, times and angles converted to SI (angles in degrees)
from the project units; IfcBoolean -> xsd:boolean, IfcInteger / IfcCountMeasure -> xsd:integer,
other numbers -> xsd:double, text -> xsd:string. Property sets of an element's type apply to the
element unless the element has a set of the same name (IFC occurrence-overrides-type rule).

A SPARQL query for the fire rating of every element::

    SELECT ?e ?v WHERE { ?e props:fireRating/rdf:value ?v }
"""

from __future__ import annotations

import re
from urllib.parse import quote

import ifcopenshell

from campata import vocab
from campata.ifc.units import QUANTITY_MEASURES, SiConverter, measure_unit
from campata.ifc2rdf.context import RDF_VALUE, GraphContext
from campata.ifc2rdf.ntriples import XSD_BOOLEAN, XSD_DOUBLE, XSD_INTEGER, XSD_STRING, iri, literal

QUDT_UNIT_PRED = iri(vocab.QUDT + "unit")
PROPERTY_SET = iri(vocab.CAMPATA + "propertySet")
PROPERTY_NAME = iri(vocab.CAMPATA + "propertyName")

_WORDS = re.compile(r"[^0-9A-Za-z\u00C0-\uFFFF]+")
_INTEGER_MEASURES = {"IfcInteger", "IfcCountMeasure", "IfcDimensionCount"}
_BOOLEAN_MEASURES = {"IfcBoolean"}
_TEXT_MEASURES = {"IfcLabel", "IfcText", "IfcIdentifier", "IfcDateTime", "IfcDate", "IfcTime"}


def props_local_name(name: str) -> str:
    """PROPS lowerCamelCase local name of a property name.

    >>> props_local_name("IsExternal"), props_local_name("Bearing Type"), props_local_name("U-Value")
    ('isExternal', 'bearingType', 'uValue')
    """
    parts = [p for p in _WORDS.split(name) if p]
    if not parts:
        return "property"
    head = parts[0][0].lower() + parts[0][1:]
    local = head + "".join(p[0].upper() + p[1:] for p in parts[1:])
    if local[0].isdigit():
        local = "p" + local
    return quote(local, safe="")


class _ValueFormatter:
    def __init__(self, ifc_file: ifcopenshell.file):
        self.si = SiConverter(ifc_file)

    def typed(self, value: object, measure: str) -> tuple[str, str | None] | None:
        """(literal term, QUDT unit IRI or None) of a value of an IFC measure type."""
        if value is None:
            return None
        if isinstance(value, tuple):  # e.g. IfcCompoundPlaneAngleMeasure: kept as text
            return literal(" ".join(str(v) for v in value), XSD_STRING), None
        unit = measure_unit(measure)
        if unit is not None and isinstance(value, (int, float)) and not isinstance(value, bool):
            unit_type, unit_iri = unit
            return literal(float(value) * self.si.scale(unit_type), XSD_DOUBLE), unit_iri
        if isinstance(value, bool) or measure in _BOOLEAN_MEASURES:
            if isinstance(value, str):  # IfcLogical: TRUE / FALSE / UNKNOWN
                if value.upper() in ("T", "TRUE", "F", "FALSE"):
                    return literal(value.upper().startswith("T"), XSD_BOOLEAN), None
                return literal(value, XSD_STRING), None
            return literal(bool(value), XSD_BOOLEAN), None
        if measure in _INTEGER_MEASURES and isinstance(value, (int, float)) and float(value).is_integer():
            return literal(int(value), XSD_INTEGER), None
        if isinstance(value, (int, float)):
            return literal(float(value), XSD_DOUBLE), None
        return literal(str(value), XSD_STRING), None


def _single_values(prop: ifcopenshell.entity_instance) -> list[tuple[object, str]]:
    """(python value, measure type) pairs of one IfcProperty (single, enumerated, bounded, list)."""
    if prop.is_a("IfcPropertySingleValue"):
        v = prop.NominalValue
        return [(v.wrappedValue, v.is_a())] if v is not None else []
    if prop.is_a("IfcPropertyEnumeratedValue"):
        return [(v.wrappedValue, v.is_a()) for v in (prop.EnumerationValues or ())]
    if prop.is_a("IfcPropertyListValue"):
        return [(v.wrappedValue, v.is_a()) for v in (prop.ListValues or ())]
    if prop.is_a("IfcPropertyBoundedValue"):
        return [
            (v.wrappedValue, v.is_a())
            for v in (prop.LowerBoundValue, prop.UpperBoundValue)
            if v is not None
        ]
    return []


def _definition_rows(ctx: GraphContext, definition, fmt: _ValueFormatter) -> list[tuple[str, str]]:
    """Write the value nodes of one property or quantity set; returns (predicate, node) pairs."""
    add = ctx.writer.add
    set_name = definition.Name or ""
    base = vocab.model_iri(ctx.model_id) + ":pset:" + quote(definition.GlobalId, safe="_$-.")
    rows: list[tuple[str, str]] = []
    set_literal = literal(set_name)
    if definition.is_a("IfcPropertySet"):
        items = [(p.Name, _single_values(p)) for p in (definition.HasProperties or ())]
    elif definition.is_a("IfcElementQuantity"):
        items = []
        for q in definition.Quantities or ():
            measure = QUANTITY_MEASURES.get(q.is_a())
            if measure is None or len(q) < 4:
                continue
            items.append((q.Name, [(q[3], measure)]))
    else:
        return rows
    for name, values in items:
        if not name or not values:
            continue
        node = iri(base + ":" + quote(name, safe=""))
        wrote = False
        for value, measure in values:
            typed = fmt.typed(value, measure)
            if typed is None:
                continue
            term, unit_iri = typed
            add(node, RDF_VALUE, term)
            if unit_iri and not wrote:
                add(node, QUDT_UNIT_PRED, iri(unit_iri))
            wrote = True
        if not wrote:
            continue
        add(node, PROPERTY_SET, set_literal)
        add(node, PROPERTY_NAME, literal(name))
        rows.append((iri(vocab.PROPS + props_local_name(name)), node))
    return rows


def write_properties(ctx: GraphContext, element_ids: set[int], progress=None) -> int:
    """Write property and quantity values of the given elements; returns the properties linked."""
    f = ctx.ifc_file
    fmt = _ValueFormatter(f)
    add = ctx.writer.add
    cache: dict[int, list[tuple[str, str]]] = {}

    def rows_of(definition) -> list[tuple[str, str]]:
        key = definition.id()
        rows = cache.get(key)
        if rows is None:
            rows = _definition_rows(ctx, definition, fmt)
            cache[key] = rows
        return rows

    # Occurrence sets first, remembering their names to let them override the type's sets.
    own_sets: dict[int, set[str]] = {}
    linked = 0
    rels = f.by_type("IfcRelDefinesByProperties")
    total = len(rels) or 1
    for i, rel in enumerate(rels):
        definition = rel.RelatingPropertyDefinition
        if definition is None or isinstance(definition, tuple) or not definition.is_a("IfcPropertySetDefinition"):
            continue
        related = [o for o in rel.RelatedObjects or () if o.id() in element_ids]
        if not related:
            continue
        rows = rows_of(definition)
        for obj in related:
            own_sets.setdefault(obj.id(), set()).add(definition.Name or "")
            subject = ctx.term(obj)
            for pred, node in rows:
                add(subject, pred, node)
            linked += len(rows)
        if progress and i % 2000 == 0:
            progress(0.8 * i / total)
    type_rels = f.by_type("IfcRelDefinesByType")
    for rel in type_rels:
        type_obj = rel.RelatingType
        sets = [s for s in (getattr(type_obj, "HasPropertySets", None) or ()) if s.is_a("IfcPropertySetDefinition")]
        if not sets:
            continue
        for obj in rel.RelatedObjects or ():
            if obj.id() not in element_ids:
                continue
            subject = ctx.term(obj)
            overridden = own_sets.get(obj.id(), ())
            for definition in sets:
                if (definition.Name or "") in overridden:
                    continue
                rows = rows_of(definition)
                for pred, node in rows:
                    add(subject, pred, node)
                linked += len(rows)
    if progress:
        progress(1.0)
    return linked
