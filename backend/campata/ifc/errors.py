"""Typed errors raised while reading an IFC model; the API maps each to a clear HTTP answer."""

from __future__ import annotations


class IfcError(Exception):
    """Base class of every error about an IFC model's content."""


class IfcParseError(IfcError):
    """The file is not an IFC-SPF file, or it is truncated or malformed."""


class ValueTooLargeError(IfcError):
    """A value of the model (a long text, an embedded image or blob) is larger than the graph store
    reads as one statement; the message names the element, the property and the size."""


class UnsupportedSchemaError(IfcError):
    """The file declares a schema this platform cannot read (the message names it)."""

    def __init__(self, schema: str, message: str | None = None):
        self.schema = schema
        super().__init__(message or f"unsupported IFC schema {schema!r}")


class GeoreferenceError(IfcError, ValueError):
    """A georeference that cannot be right: latitude outside [-90, 90], NaN, non-positive scale, an
    unknown coordinate reference system."""
