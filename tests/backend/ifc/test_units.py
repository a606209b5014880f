"""Project units and SI conversion factors."""

from __future__ import annotations

import math

import ifcopenshell
import pytest

from campata.ifc.units import SiConverter, length_unit_m, measure_unit


@pytest.mark.parametrize(
    "rel, metres",
    [
        ("ifcopenshell-geolocation/geolocation-mapconversion.ifc", 0.001),  # .MILLI. METRE
        ("ifcopenshell-geolocation/geolocation-unit2.ifc", 1.0),  # METRE
        ("ifcopenshell-geolocation/geolocation-unit3.ifc", 0.01),  # .CENTI. METRE
        ("web-ifc-buildings/Office_A_20110811.ifc", 1.0),  # METRE (IFC2X3)
    ],
)
def test_length_unit_in_metres(ifc_dir, rel, metres):
    assert length_unit_m(ifcopenshell.open(str(ifc_dir / rel))) == pytest.approx(metres)


def test_plane_angles_are_converted_to_degrees(ifc_dir):
    # geolocation-unit2.ifc declares the degree (IfcConversionBasedUnit 'degree', 0.01745 rad).
    f = ifcopenshell.open(str(ifc_dir / "ifcopenshell-geolocation/geolocation-unit2.ifc"))
    assert SiConverter(f).scale("PLANEANGLEUNIT") == pytest.approx(1.0, rel=1e-6)


def test_radian_projects_give_degrees_per_radian(ifc_dir):
    f = ifcopenshell.open(
        str(ifc_dir / "ifc43-sample-models/building-elements/wall-extrusion/wall-extruded-solid.ifc")
    )
    assert SiConverter(f).scale("PLANEANGLEUNIT") == pytest.approx(180 / math.pi, rel=1e-9)


def test_measures_map_to_qudt_units():
    assert measure_unit("IfcAreaMeasure") == ("AREAUNIT", "http://qudt.org/vocab/unit/M2")
    assert measure_unit("IfcMassMeasure")[1] == "http://qudt.org/vocab/unit/KiloGM"
    assert measure_unit("IfcRatioMeasure") is None
