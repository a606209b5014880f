"""Opening IFC files: real files open, bad ones fail with a typed, explicit error."""

from __future__ import annotations

import pytest

from campata.ifc.errors import IfcParseError, UnsupportedSchemaError
from campata.ifc.reader import check_ifc_file, declared_schema, open_ifc


@pytest.mark.parametrize(
    "rel, schema",
    [
        ("web-ifc-buildings/duplex.ifc", "IFC2X3"),
        ("web-ifc-buildings/AC20-FZK-Haus.ifc", "IFC4"),
        ("ifc43-sample-models/building-elements/wall-extrusion/wall-extruded-solid.ifc", "IFC4X3_ADD2"),
    ],
)
def test_supported_schemas_open(ifc_dir, rel, schema):
    f = open_ifc(ifc_dir / rel)
    assert f.schema_identifier == schema


def test_not_an_ifc_is_a_parse_error(tmp_path):
    path = tmp_path / "photo.ifc"
    path.write_bytes(b"\xff\xd8\xff\xe0JFIF not a model at all")
    with pytest.raises(IfcParseError, match="not an IFC-SPF file"):
        open_ifc(path)


def test_empty_file_is_a_parse_error(tmp_path):
    path = tmp_path / "empty.ifc"
    path.write_bytes(b"")
    with pytest.raises(IfcParseError):
        open_ifc(path)


def test_truncated_ifc_is_a_parse_error(ifc_dir, tmp_path):
    data = (ifc_dir / "web-ifc-buildings/Office_A_20110811.ifc").read_bytes()
    path = tmp_path / "half.ifc"
    path.write_bytes(data[: len(data) // 2])
    with pytest.raises(IfcParseError, match="truncated"):
        open_ifc(path)


def test_missing_file_is_a_parse_error(tmp_path):
    with pytest.raises(IfcParseError, match="does not exist"):
        open_ifc(tmp_path / "nothing.ifc")


def test_unknown_schema_names_the_schema(ifc_dir, tmp_path):
    text = (ifc_dir / "ifc43-sample-models/building-elements/wall-extrusion/wall-extruded-solid.ifc").read_text()
    path = tmp_path / "future.ifc"
    assert "'IFC4X3_ADD2'" in text
    path.write_text(text.replace("'IFC4X3_ADD2'", "'IFC9X1'", 1))
    assert declared_schema(path) == "IFC9X1"
    with pytest.raises(UnsupportedSchemaError, match="IFC9X1") as info:
        open_ifc(path)
    assert info.value.schema == "IFC9X1"


@pytest.mark.parametrize(
    "rel, schema",
    [
        ("xbim-openroads-ifc4x3-road/test1_OpenRoadsDesigner_IFC4X3_RC4.ifc", "IFC4X3_RC4"),
        ("web-ifc-buildings/KIT-Simple-Road-Test-Web-IFC4x3_RC2.ifc", "IFC4X3_RC2"),
        ("ifc-infra-unit-test/Georeferencing-Tin-12d-1/Georeferencing-Tin-12d-1.ifc", "IFC4X3_RC3"),
    ],
)
def test_draft_ifc43_schemas_are_refused_with_advice(ifc_dir, rel, schema):
    with pytest.raises(UnsupportedSchemaError, match="draft of IFC 4.3.*IFC4X3_ADD2") as info:
        check_ifc_file(ifc_dir / rel)
    assert info.value.schema == schema
