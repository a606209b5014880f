"""The SQLite index: catalogue rows, the R*Tree proximity search, element boxes, job claiming."""

from __future__ import annotations

import threading
from pathlib import Path

import numpy as np
import pytest
from geographiclib.geodesic import Geodesic

from campata.index import Extent, Index, JobRecord, ModelRecord, SceneRecord, utc_now

GEOD = Geodesic.WGS84


@pytest.fixture
def index(tmp_path: Path):
    idx = Index(tmp_path / "index.sqlite")
    idx.insert_scene(SceneRecord(id="s1", name="Volto Santo", description="", created_at=utc_now()))
    yield idx
    idx.close()


def _model(model_id: str, extent: Extent | None = None, *, sha: str | None = None, status: str = "ready",
           scene_id: str = "s1") -> ModelRecord:
    now = utc_now()
    return ModelRecord(id=model_id, scene_id=scene_id, name=model_id, filename=f"{model_id}.ifc",
                       sha256=sha or model_id.ljust(64, "0"), size_bytes=1, source_key=f"ifc/{model_id}",
                       status=status, created_at=now, updated_at=now, extent=extent)


def test_index_uses_write_ahead_logging(index: Index) -> None:
    assert index.read().execute("PRAGMA journal_mode").fetchone()[0] == "wal"


def test_scene_names_are_unique_regardless_of_case(index: Index) -> None:
    from campata.index import DuplicateSceneNameError

    with pytest.raises(DuplicateSceneNameError):
        index.insert_scene(SceneRecord(id="s2", name="volto santo", description="", created_at=utc_now()))


def test_nearby_returns_models_within_the_radius_nearest_first_with_geodesic_distances(index: Index) -> None:
    lat, lon = 40.86919, 14.25741
    # a model around the point, one ~120 m north, one ~180 m east, one ~400 m south
    north = GEOD.Direct(lat, lon, 0.0, 120.0)
    east = GEOD.Direct(lat, lon, 90.0, 180.0)
    south = GEOD.Direct(lat, lon, 180.0, 400.0)
    index.put_model(_model("here", Extent(lat - 1e-4, lon - 1e-4, lat + 1e-4, lon + 1e-4)))
    index.put_model(_model("north", Extent(north["lat2"], north["lon2"] - 1e-4, north["lat2"] + 1e-3, north["lon2"] + 1e-4)))
    index.put_model(_model("east", Extent(east["lat2"] - 1e-4, east["lon2"], east["lat2"] + 1e-4, east["lon2"] + 1e-3)))
    index.put_model(_model("south", Extent(south["lat2"] - 1e-3, south["lon2"] - 1e-4, south["lat2"], south["lon2"] + 1e-4)))
    found = index.models_near(lat, lon, 200.0)
    assert [n.model.id for n in found] == ["here", "north", "east"]
    assert found[0].distance_m == 0.0
    assert found[1].distance_m == pytest.approx(120.0, abs=0.01)
    assert found[2].distance_m == pytest.approx(180.0, abs=0.01)
    assert [n.model.id for n in index.models_near(lat, lon, 500.0)][-1] == "south"


def test_nearby_finds_a_model_on_the_other_side_of_the_antimeridian(index: Index) -> None:
    # Taveuni, Fiji: the 180th meridian crosses the island
    index.put_model(_model("fiji", Extent(-16.80, -179.9990, -16.79, -179.9980)))
    index.put_model(_model("crossing", Extent(-16.70, 179.9990, -16.69, -179.9990)))
    west = GEOD.Direct(-16.795, -179.9990, 270.0, 150.0)  # 150 m west of the first extent, east longitude
    assert west["lon2"] > 179.99
    found = index.models_near(west["lat2"], west["lon2"], 200.0)
    assert [n.model.id for n in found] == ["fiji"]
    assert found[0].distance_m == pytest.approx(150.0, abs=0.05)
    inside = index.models_near(-16.695, -180.0 + 0.0005, 10.0)
    assert [(n.model.id, n.distance_m) for n in inside] == [("crossing", 0.0)]


def test_nearby_near_the_pole_searches_every_longitude(index: Index) -> None:
    index.put_model(_model("station", Extent(89.9990, -120.0, 89.9992, -119.0)))
    found = index.models_near(89.9995, 60.0, 200.0)
    assert [n.model.id for n in found] == ["station"]
    expected = min(GEOD.Inverse(89.9995, 60.0, 89.9992, x)["s12"] for x in np.linspace(-120, -119, 201))
    assert found[0].distance_m == pytest.approx(expected, abs=0.05)


def test_models_being_deleted_and_models_without_extent_are_not_found(index: Index) -> None:
    index.put_model(_model("a", Extent(10.0, 10.0, 10.001, 10.001)))
    index.put_model(_model("b"))
    assert [n.model.id for n in index.models_near(10.0005, 10.0005, 50)] == ["a"]
    index.update_model("a", status="deleting")
    assert index.models_near(10.0005, 10.0005, 50) == []
    assert index.get_model("a") is None and index.get_model("a", include_hidden=True) is not None
    index.update_model("a", status="ready")
    assert [n.model.id for n in index.models_near(10.0005, 10.0005, 50)] == ["a"]


def test_changing_the_extent_moves_the_model_in_the_spatial_index(index: Index) -> None:
    index.put_model(_model("m", Extent(10.0, 10.0, 10.001, 10.001)))
    index.update_model("m", extent=Extent(20.0, 20.0, 20.001, 20.001))
    assert index.models_near(10.0005, 10.0005, 100) == []
    assert [n.model.id for n in index.models_near(20.0005, 20.0005, 100)] == ["m"]
    rows = index.read().execute("SELECT COUNT(*) FROM model_extents WHERE model_id = 'm'").fetchone()[0]
    assert rows == 1


def test_only_one_of_two_concurrent_claims_of_the_same_file_wins(index: Index) -> None:
    results: list = []
    barrier = threading.Barrier(8)

    def claim(i: int) -> None:
        barrier.wait()
        results.append(index.claim_model(_model(f"m{i}", sha="f" * 64, status="queued")))

    threads = [threading.Thread(target=claim, args=(i,)) for i in range(8)]
    for t in threads:
        t.start()
    for t in threads:
        t.join()
    winners = [r for r in results if r is None]
    assert len(winners) == 1
    assert len({r.id for r in results if r is not None}) == 1
    assert len(index.list_models("s1")) == 1


def test_element_boxes_come_back_as_arrays_in_the_model_frame(index: Index) -> None:
    index.put_model(_model("m"))
    boxes = [
        {"global_id": "B", "ifc_class": "IfcBeam", "name": "girder", "min_xyz": (0, 0, 0), "max_xyz": (25, 1, 1.5)},
        {"global_id": "A", "ifc_class": "IfcColumn", "name": None, "min_xyz": (-1, -1, -10), "max_xyz": (1, 1, 0)},
        {"global_id": "A", "ifc_class": "IfcColumn", "name": "dup", "min_xyz": (9, 9, 9), "max_xyz": (9, 9, 9)},
    ]
    assert index.replace_element_boxes("m", boxes) == 2
    eb = index.element_boxes("m")
    assert eb.global_ids == ["A", "B"]
    assert eb.ifc_classes == ["IfcColumn", "IfcBeam"]
    np.testing.assert_array_equal(eb.min_xyz, [[-1, -1, -10], [0, 0, 0]])
    np.testing.assert_array_equal(eb.max_xyz, [[1, 1, 0], [25, 1, 1.5]])
    assert len(index.element_boxes("nothing")) == 0 and index.element_boxes("nothing").min_xyz.shape == (0, 3)


def test_deleting_a_model_removes_its_row_extent_and_boxes(index: Index) -> None:
    index.put_model(_model("m", Extent(1, 1, 1.001, 1.001)))
    index.replace_element_boxes("m", [{"global_id": "A", "ifc_class": "IfcWall", "name": None,
                                       "min_xyz": (0, 0, 0), "max_xyz": (1, 1, 1)}])
    index.delete_model("m")
    db = index.read()
    for table in ("models", "element_boxes", "model_extents"):
        col = "id" if table == "models" else "model_id"
        assert db.execute(f"SELECT COUNT(*) FROM {table} WHERE {col} = 'm'").fetchone()[0] == 0


def _job(job_id: str) -> JobRecord:
    now = utc_now()
    return JobRecord(id=job_id, kind="k", model_id=None, status="queued", stage="queued", percent=0, message=None,
                     payload={}, attempts=0, worker=None, created_at=now, started_at=None, finished_at=None,
                     updated_at=now)


def test_a_queued_job_is_claimed_by_exactly_one_worker(tmp_path: Path, index: Index) -> None:
    index.insert_job(_job("j1"))
    other = Index(tmp_path / "index.sqlite")  # a second process's view of the same file
    claims: list = []
    barrier = threading.Barrier(2)

    def claim(idx: Index, name: str) -> None:
        barrier.wait()
        claims.append(idx.claim_job(name, ("k",)))

    threads = [threading.Thread(target=claim, args=(index, "w1")), threading.Thread(target=claim, args=(other, "w2"))]
    for t in threads:
        t.start()
    for t in threads:
        t.join()
    other.close()
    got = [c for c in claims if c is not None]
    assert len(got) == 1 and got[0].status == "running" and got[0].attempts == 1


def test_model_georeference_is_a_georeference_object_or_none(index: Index) -> None:
    from campata.ifc.georef import Georeference, model_to_wgs84

    index.put_model(_model("plain"))
    index.put_model(_model("placed"))
    index.update_model("placed", georeference={"latitude_deg": 40.86919, "longitude_deg": 14.25741, "altitude_m": 62.0,
                                              "azimuth_deg": 332.0, "scale": 1.0, "source": "map_conversion",
                                              "crs": "EPSG:32633"})
    assert index.model_georeference("plain") is None and index.model_georeference("absent") is None
    g = index.model_georeference("placed")
    assert isinstance(g, Georeference) and g.source == "map_conversion" and g.crs == "EPSG:32633"
    lat, lon, alt = model_to_wgs84(g, (0.0, 0.0, 0.0))
    assert (round(lat, 9), round(lon, 9), round(alt, 6)) == (40.86919, 14.25741, 62.0)
