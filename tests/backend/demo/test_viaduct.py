"""The demo Volto Santo viaduct: a valid, deterministic IFC4X3_ADD2 bridge, georeferenced where the
paper's viaduct is."""

from __future__ import annotations

from collections import Counter

import ifcopenshell
import ifcopenshell.util.element
import ifcopenshell.util.unit
import ifcopenshell.validate
import pyproj
import pytest
from geographiclib.geodesic import Geodesic

from campata.demo.viaduct import DEMO_SCENE_NAME, write_viaduct
from campata.ifc.georef import georeference_from_map_conversion, georeference_from_site
from campata.ifc2rdf import convert

TARGET = (40.86919, 14.25741)


@pytest.fixture(scope="module")
def demo(tmp_path_factory):
    path = write_viaduct(tmp_path_factory.mktemp("demo") / "volto-santo.ifc")
    return path, ifcopenshell.open(str(path))


def test_scene_name_is_volto_santo():
    assert DEMO_SCENE_NAME == "Volto Santo"


def test_demo_is_schema_valid_ifc4x3_add2_in_metres(demo):
    path, f = demo
    assert f.schema_identifier == "IFC4X3_ADD2"
    assert ifcopenshell.util.unit.calculate_unit_scale(f) == 1.0
    log = ifcopenshell.validate.json_logger()
    ifcopenshell.validate.validate(f, log, express_rules=False)
    assert log.statements == []


def test_nine_spans_have_the_expected_members(demo):
    _, f = demo
    counts = Counter(e.is_a() for e in f.by_type("IfcElement"))
    # 9 spans x (6 girders + 1 slab + 2 parapets); 8 piers x (2 stems, cap, pile cap, 6 piles,
    # 12 bearings); 2 abutments x (wall, pile cap, 6 piles, 6 bearings).
    assert counts == {
        "IfcBeam": 9 * 6 + 8,
        "IfcSlab": 9,
        "IfcRailing": 18,
        "IfcColumn": 16,
        "IfcFooting": 10,
        "IfcPile": 60,
        "IfcBearing": 8 * 12 + 2 * 6,
        "IfcWall": 2,
    }


def test_spatial_structure_is_site_bridge_and_bridge_parts(demo):
    _, f = demo
    site, = f.by_type("IfcSite")
    bridge, = f.by_type("IfcBridge")
    assert ifcopenshell.util.element.get_aggregate(bridge) == site
    kinds = Counter(p.PredefinedType for p in f.by_type("IfcBridgePart"))
    assert kinds == {"SUPERSTRUCTURE": 1, "SUBSTRUCTURE": 1, "PIER": 8, "ABUTMENT": 2, "FOUNDATION": 10}
    for pile in f.by_type("IfcPile"):
        assert ifcopenshell.util.element.get_container(pile).PredefinedType == "FOUNDATION"


def test_every_element_has_an_inspection_pset_a_common_pset_and_a_material(demo):
    _, f = demo
    for element in f.by_type("IfcElement"):
        psets = ifcopenshell.util.element.get_psets(element)
        assert 1 <= psets["Campata_Inspection"]["ConditionRating"] <= 5
        assert any(name.startswith("Pset_") and name.endswith("Common") for name in psets)
        names = {m.Name for m in ifcopenshell.util.element.get_materials(element)}
        assert names & {"Concrete C35/45", "Concrete C25/30", "Steel-laminated elastomer"}


def test_model_origin_maps_to_the_volto_santo_viaduct_within_a_centimetre(demo):
    _, f = demo
    conv, = f.by_type("IfcMapConversion")
    assert conv.TargetCRS.Name == "EPSG:32633"
    # Independent of campata: PROJ's inverse UTM of the file's eastings and northings.
    lon, lat = pyproj.Transformer.from_crs("EPSG:32633", "EPSG:4326", always_xy=True).transform(
        conv.Eastings, conv.Northings
    )
    assert Geodesic.WGS84.Inverse(lat, lon, *TARGET)["s12"] < 0.01
    g = georeference_from_map_conversion(f)
    assert Geodesic.WGS84.Inverse(g.latitude_deg, g.longitude_deg, *TARGET)["s12"] < 0.01
    # The combined scale factor makes model metres ground metres.
    assert g.scale == pytest.approx(1.0, abs=1e-6)


def test_site_reference_and_map_conversion_agree(demo):
    _, f = demo
    a, b = georeference_from_map_conversion(f), georeference_from_site(f)
    assert Geodesic.WGS84.Inverse(a.latitude_deg, a.longitude_deg, b.latitude_deg, b.longitude_deg)["s12"] < 0.01
    assert a.azimuth_deg == pytest.approx(b.azimuth_deg, abs=1e-4)
    assert a.altitude_m == pytest.approx(b.altitude_m)


def test_output_is_deterministic(tmp_path):
    a = write_viaduct(tmp_path / "a.ifc", spans=3)
    b = write_viaduct(tmp_path / "b.ifc", spans=3)
    lines_a = a.read_text().replace("a.ifc", "").splitlines()
    lines_b = b.read_text().replace("b.ifc", "").splitlines()
    differing = [(x, y) for x, y in zip(lines_a, lines_b) if x != y]
    assert len(lines_a) == len(lines_b) and not differing, differing[:3]


def test_deck_sits_on_bearings_on_pier_caps(demo, tmp_path):
    path, f = demo
    conv = convert(path, model_id="demo", out_dir=tmp_path)
    assert conv.element_count == len(f.by_type("IfcElement")) == len(conv.element_boxes)
    tops = {}
    for box in conv.element_boxes:
        tops.setdefault(box.ifc_class, set()).add(round(box.max_xyz[2], 6))
    assert tops["IfcSlab"] == {7.25}
    assert tops["IfcBearing"] == {5.8}
    assert tops["IfcPile"] == {-2.0}
    # The deck spans 9 x 25 m along model X.
    slabs = [b for b in conv.element_boxes if b.ifc_class == "IfcSlab"]
    assert min(b.min_xyz[0] for b in slabs) == pytest.approx(0.0)
    assert max(b.max_xyz[0] for b in slabs) == pytest.approx(225.0)


def test_zero_spans_is_refused(tmp_path):
    with pytest.raises(ValueError):
        write_viaduct(tmp_path / "x.ifc", spans=0)
