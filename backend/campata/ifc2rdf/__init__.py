"""IFC model -> knowledge graph (N-Triples) and element bounding boxes; see convert.py."""

from campata.ifc2rdf.convert import Conversion, convert
from campata.ifc2rdf.geometry import ElementBox

__all__ = ["Conversion", "ElementBox", "convert"]
