"""Opening an IFC-SPF file (ISO 10303-21) with typed errors instead of ifcopenshell's generic ones.

ifcopenshell reads a file cut short without complaint (it keeps the entities it got), so the end
of the exchange structure is checked first: ISO 10303-21 clause 5 ends every file with the
``END-ISO-10303-21;`` keyword.
"""

from __future__ import annotations

import os
import re
from pathlib import Path

import ifcopenshell

from campata.ifc.errors import IfcParseError, UnsupportedSchemaError

SUPPORTED_SCHEMAS = ("IFC2X3", "IFC4", "IFC4X3_ADD2")

_HEADER_SCHEMA = re.compile(rb"FILE_SCHEMA\s*\(\s*\(\s*'([^']*)'", re.IGNORECASE)
_TAIL_BYTES = 4096
HEADER_BYTES = 65536
"""How much of the start of a file is searched for its FILE_SCHEMA."""


def schema_in_header(head: bytes) -> str | None:
    """The schema named by FILE_SCHEMA in the first bytes of a file, upper case; None without one."""
    match = _HEADER_SCHEMA.search(head)
    return match.group(1).decode("ascii", "replace").strip().upper() if match else None


def declared_schema(path: Path) -> str | None:
    """The schema named in the file's HEADER section, or None when there is no readable header."""
    with open(path, "rb") as fh:
        return schema_in_header(fh.read(HEADER_BYTES))


def check_schema(schema: str) -> None:
    """Raise :class:`UnsupportedSchemaError` unless ``schema`` (as :func:`schema_in_header` gives it)
    is one Campata reads; the draft IFC4X3_RC schemas are named as such."""
    if schema.startswith("IFC4X3_RC"):
        raise UnsupportedSchemaError(
            schema, f"{schema} is a draft of IFC 4.3 that cannot be read; export the model as IFC4X3_ADD2"
        )
    if schema not in SUPPORTED_SCHEMAS:
        raise UnsupportedSchemaError(
            schema, f"unknown schema {schema!r}: Campata reads {', '.join(SUPPORTED_SCHEMAS)} models"
        )


def _check_complete(path: Path) -> None:
    size = os.path.getsize(path)
    with open(path, "rb") as fh:
        head = fh.read(32)
        fh.seek(max(0, size - _TAIL_BYTES))
        tail = fh.read()
    if not head.lstrip().upper().startswith(b"ISO-10303-21;"):
        raise IfcParseError(f"{path.name} is not an IFC-SPF file (no ISO-10303-21 header)")
    if b"END-ISO-10303-21;" not in tail.upper():
        raise IfcParseError(
            f"{path.name} is truncated: it does not end with END-ISO-10303-21; ({size} bytes)"
        )


def check_ifc_file(path: Path) -> str:
    """The cheap checks of :func:`open_ifc` without parsing: returns the declared schema."""
    path = Path(path)
    if not path.is_file():
        raise IfcParseError(f"{path} does not exist")
    _check_complete(path)
    schema = declared_schema(path)
    if schema is None:
        raise IfcParseError(f"{path.name} has no FILE_SCHEMA in its header")
    check_schema(schema)
    return schema


def open_ifc(path: Path) -> ifcopenshell.file:
    """Open and parse an IFC file.

    Raises :class:`IfcParseError` for a file that is not IFC-SPF or is truncated, and
    :class:`UnsupportedSchemaError` for a schema other than IFC2X3, IFC4 and IFC4X3_ADD2 (the
    draft IFC4X3_RC1..RC4 schemas included: ifcopenshell has no definition of them).
    """
    path = Path(path)
    schema = check_ifc_file(path)
    try:
        ifc_file = ifcopenshell.open(str(path))
    except ifcopenshell.SchemaError as exc:
        raise UnsupportedSchemaError(
            schema, f"unsupported IFC schema {schema!r}; supported: {', '.join(SUPPORTED_SCHEMAS)}"
        ) from exc
    except (ifcopenshell.Error, RuntimeError, OSError) as exc:
        raise IfcParseError(f"{path.name} could not be parsed: {exc}") from exc
    if ifc_file.schema_identifier.upper() not in SUPPORTED_SCHEMAS and ifc_file.schema not in SUPPORTED_SCHEMAS:
        raise UnsupportedSchemaError(
            ifc_file.schema_identifier,
            f"unsupported IFC schema {ifc_file.schema_identifier!r}; "
            f"supported: {', '.join(SUPPORTED_SCHEMAS)}",
        )
    if not ifc_file.by_type("IfcProject"):
        raise IfcParseError(f"{path.name} has no IfcProject: not a usable IFC model")
    return ifc_file
