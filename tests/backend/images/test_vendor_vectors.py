"""Third-party photos in their vendors' layouts (tests/vectors/image-pose/vendors.json): the reader
gets each vendor's pose, field of view and capture time, and exiftool reads the same tags."""

from __future__ import annotations

import json
import shutil
import subprocess
from datetime import UTC
from pathlib import Path

import pytest
from PIL import Image

from campata.images.reader import read_metadata

VECTORS = Path(__file__).resolve().parents[2] / "vectors" / "image-pose"
DOC = json.loads((VECTORS / "vendors.json").read_text())
CASES = {c["name"]: c for c in DOC["cases"]}
TOL = DOC["tolerances"]


def _read(case):
    with Image.open(VECTORS / case["file"]) as image:
        return read_metadata(image)


def _angle_diff(a: float, b: float) -> float:
    return abs((a - b + 180.0) % 360.0 - 180.0)


def _iso(meta) -> str | None:
    t = meta.captured_at
    if t is None:
        return None
    if t.tzinfo is None:
        return t.isoformat(timespec="seconds") if t.microsecond == 0 else t.isoformat(timespec="milliseconds")
    return t.astimezone(UTC).isoformat(timespec="milliseconds").replace("+00:00", "Z")


@pytest.mark.parametrize("name", sorted(CASES))
def test_each_vendor_vector_reads_as_the_vendor_documents_it(name):
    case = CASES[name]
    exp = case["expected"]
    meta = _read(case)
    pose = meta.pose
    assert pose is not None, meta.pose_problem
    assert pose.source == exp["source"]
    if exp.get("heading_deg") is None:
        assert pose.q_cameraToEnu is None and pose.orientation == "none"
    else:
        assert _angle_diff(pose.heading_deg, exp["heading_deg"]) <= TOL["angle_deg"]
        assert pose.pitch_deg == pytest.approx(exp["pitch_deg"], abs=TOL["angle_deg"])
        assert pose.roll_deg == pytest.approx(exp["roll_deg"], abs=TOL["angle_deg"])
    if "altitude_m" in exp:
        if exp["altitude_m"] is None:
            assert pose.altitude_m is None
        else:
            assert pose.altitude_m == pytest.approx(exp["altitude_m"], abs=exp.get("altitude_tolerance_m",
                                                                                   TOL["altitude_m"]))
    if "relative_altitude_m" in exp:
        assert pose.relative_altitude_m == (None if exp["relative_altitude_m"] is None else
                                            pytest.approx(exp["relative_altitude_m"], abs=TOL["altitude_m"]))
    for key in ("position_uncertainty_m", "vertical_uncertainty_m"):
        if key in exp:
            assert getattr(pose, key) == pytest.approx(exp[key], abs=TOL["uncertainty_m"])
    if "registration_mode" in exp:
        assert pose.registration_mode == exp["registration_mode"]
    if "hfov_deg" in exp:
        assert meta.intrinsics.hfov_deg == pytest.approx(exp["hfov_deg"], abs=TOL["fov_deg"])
    if "vfov_deg" in exp:
        assert meta.intrinsics.vfov_deg == pytest.approx(exp["vfov_deg"], abs=TOL["fov_deg"])
    if "intrinsics_source" in exp:
        assert meta.intrinsics.source == exp["intrinsics_source"]
    assert _iso(meta) == exp["captured_at"]
    assert (meta.captured_at is not None and meta.captured_at.tzinfo is not None) == exp["zone_known"]
    said = " | ".join([*pose.notes, *meta.warnings])
    if "warning_contains" in exp:
        assert exp["warning_contains"] in said
    if "no_warning_contains" in exp:
        assert exp["no_warning_contains"] not in said


def _exiftool(paths):
    if shutil.which("exiftool") is None:
        pytest.fail("exiftool is not installed (Debian package libimage-exiftool-perl)")
    out = subprocess.run(["exiftool", "-j", "-n", "-a", "-G1", *map(str, paths)], capture_output=True, text=True,
                         check=True)
    return {Path(d["SourceFile"]).name: d for d in json.loads(out.stdout)}


def test_exiftool_reads_the_vendor_tags_the_vectors_state_and_the_reader_uses():
    read = _exiftool([VECTORS / c["file"] for c in CASES.values()])
    for name, case in CASES.items():
        tags = read[Path(case["file"]).name]
        for tag, value in case["exiftool"].items():
            got = tags.get(tag)
            if isinstance(value, float):  # exiftool gives DJI's signed text ("+45.00") as it is
                got = float(got)
            assert got == (pytest.approx(value, abs=1e-9) if isinstance(value, float) else value), (name, tag)
    # The NED vendors' yaw, pitch and roll as exiftool reads them are the reader's heading, pitch, roll.
    for name, prefix in (("skydio-ned", "XMP-drone-skydio:CameraOrientationNED"),
                         ("parrot-anafi-ai", "XMP-drone-parrot:Camera"), ("dji-rtk-oblique-narrow", "XMP-drone-dji:Gimbal")):
        tags = read[Path(CASES[name]["file"]).name]
        suffix = "Degree" if "NED" not in prefix else ""
        pose = _read(CASES[name]).pose
        assert _angle_diff(pose.heading_deg, float(tags[f"{prefix}Yaw{suffix}"]) % 360.0) <= 1e-9
        assert pose.pitch_deg == pytest.approx(float(tags[f"{prefix}Pitch{suffix}"]), abs=1e-9)
        assert pose.roll_deg == pytest.approx(float(tags.get(f"{prefix}Roll{suffix}", 0.0)), abs=1e-9)
    # Capture times: exiftool's composite SubSecDateTimeOriginal is the instant the reader reports.
    skydio = read["skydio-ned.jpg"]
    assert skydio["Composite:SubSecDateTimeOriginal"] == "2025:11:20 16:02:11-08:00"
    assert _iso(_read(CASES["skydio-ned"])) == "2025-11-21T00:02:11.000Z"


def test_the_parrot_blocks_of_one_shot_agree_through_the_pix4d_convention():
    """Parrot writes the same attitude twice (drone-parrot in NED, Camera: in Pix4D's convention):
    read alone, the Pix4D block gives the same camera within the drone's own rounding."""
    from campata.images.orientation import hpr_from_matrix
    from campata.images.vendors import pix4d_matrix

    tags = _exiftool([VECTORS / CASES["parrot-anafi-ai"]["file"]])["parrot-anafi-ai.jpg"]
    heading, pitch, roll = hpr_from_matrix(pix4d_matrix(tags["XMP-Camera:Yaw"], tags["XMP-Camera:Pitch"],
                                                        tags["XMP-Camera:Roll"]))
    assert _angle_diff(heading, tags["XMP-drone-parrot:CameraYawDegree"]) < 0.1
    assert pitch == pytest.approx(tags["XMP-drone-parrot:CameraPitchDegree"], abs=0.01)
    assert roll == pytest.approx(tags["XMP-drone-parrot:CameraRollDegree"], abs=0.05)


def test_an_ellipsoidal_gps_altitude_without_a_geoid_model_gives_no_altitude(monkeypatch, tmp_path):
    """Rather than one off by the geoid height (31.6 m at the vector's position): the photo is
    placed as one without an altitude, and its notes say what to install."""
    from campata.geo import geoid

    monkeypatch.setattr(geoid, "DEBIAN_GRID", tmp_path / "none.gtx")
    monkeypatch.setattr(geoid, "PROJ_GRID_NAME", "none.tif")
    monkeypatch.delenv(geoid.GRID_ENV, raising=False)
    geoid._vgridshift.cache_clear()
    try:
        pose = _read(CASES["skydio-x10-ellipsoidal-gps-altitude"]).pose
    finally:
        geoid._vgridshift.cache_clear()
    assert pose.source == "drone-skydio" and pose.altitude_m is None
    assert any("proj-data" in note and "no altitude" in note for note in pose.notes), pose.notes
