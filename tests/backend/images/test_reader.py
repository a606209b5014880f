"""The pose reader: the client's vectors, an independent reader (exiftool), third-party photos,
and metadata that cannot be right."""

from __future__ import annotations

import io
import json
import math
import shutil
import subprocess
from datetime import UTC, datetime

import pytest
from PIL import Image

from campata.images.reader import magnetic_declination_deg, read_metadata

from tests.backend.testdata import require

from .conftest import break_gps_pointer, gps_exif, jpeg_bytes


def _vectors(vectors_dir):
    return json.loads((vectors_dir / "image-pose" / "expected.json").read_text())


def _cases(vectors_dir):
    return _vectors(vectors_dir)["cases"]


def _read(path):
    with Image.open(path) as image:
        return read_metadata(image)


def test_the_client_vectors_read_back_as_the_pose_that_was_written(vectors_dir):
    vectors = _vectors(vectors_dir)
    tol = vectors["tolerances"]
    assert len(vectors["cases"]) >= 5
    for case in vectors["cases"]:
        exp = case["expected"]
        meta = _read(vectors_dir / "image-pose" / case["file"])
        pose = meta.pose
        assert pose is not None, (case["name"], meta.pose_problem)
        assert pose.source == "campata-xmp"
        # Full precision through XMP: the very same doubles.
        assert pose.latitude_deg == exp["latitude_deg"]
        assert pose.longitude_deg == exp["longitude_deg"]
        assert pose.altitude_m == exp["altitude_m"]
        assert pose.altitude_ellipsoid_m == exp["altitude_ellipsoid_m"]
        for k in "xyzw":
            assert pose.q_cameraToEnu[k] == pytest.approx(exp["q_cameraToEnu"][k], abs=tol["quaternion"])
        assert pose.heading_deg == pytest.approx(exp["heading_deg"], abs=tol["angle_deg"])
        assert pose.pitch_deg == pytest.approx(exp["pitch_deg"], abs=tol["angle_deg"])
        assert pose.roll_deg == pytest.approx(exp["roll_deg"], abs=tol["angle_deg"])
        assert pose.registration_mode == exp["registration_mode"]
        assert pose.position_uncertainty_m == exp["position_uncertainty_m"]
        assert pose.heading_uncertainty_deg == exp["heading_uncertainty_deg"]
        assert meta.captured_at == datetime.fromisoformat(exp["capture_time"].replace("Z", "+00:00"))
        offset = exp.get("camera_offset")
        if offset is None:
            assert pose.camera_offset is None, case["name"]
        else:
            assert list(pose.camera_offset.t_cameraInViewer_m) == offset["t_cameraInViewer_m"]
            for k in "xyzw":
                assert pose.camera_offset.q_cameraToViewer[k] == pytest.approx(offset["q_cameraToViewer"][k], abs=tol["quaternion"])
            assert pose.camera_offset.source == offset["source"]
            assert pose.camera_offset.uncertainty_m == offset["uncertainty_m"]
        # The intrinsics refer to their own frame size and are scaled to the stored 64 x 48 image.
        k = exp["intrinsics"]
        sx = 64 / k["widthPx"]
        if "fxPx" in k:
            assert meta.intrinsics.fx_px == pytest.approx(k["fxPx"] * sx, abs=tol["intrinsics_px"])
            assert meta.intrinsics.cx_px == pytest.approx(k["cxPx"] * sx, abs=tol["intrinsics_px"])
            assert meta.intrinsics.source == "campata-xmp"
        else:
            assert meta.intrinsics.hfov_deg == pytest.approx(k["hfovDeg"], abs=1e-9)
            assert meta.intrinsics.vfov_deg == pytest.approx(k["vfovDeg"], abs=1e-9)
        # The EXIF GPS IFD says the same at its own resolution.
        gps = meta.exif["gps"]
        d, m, s = gps["GPSLatitude"]
        assert d + m / 60 + s / 3600 == pytest.approx(abs(exp["latitude_deg"]), abs=tol["gps_dms_deg"])
        assert gps["GPSLatitudeRef"] == exp["gps_latitude_ref"]
        assert gps["GPSLongitudeRef"] == exp["gps_longitude_ref"]
        assert gps["GPSImgDirectionRef"] == "T"
        assert gps["GPSImgDirection"] == pytest.approx(exp["gps_img_direction_deg"], abs=1e-12)
        assert gps["GPSMapDatum"] == "WGS-84"


def test_exiftool_reads_the_tags_the_client_writes_and_finds_the_files_valid(vectors_dir):
    cases = _cases(vectors_dir)
    files = [str(vectors_dir / "image-pose" / c["file"]) for c in cases]
    if shutil.which("exiftool") is None:
        pytest.fail("exiftool is not installed (Debian package libimage-exiftool-perl)")

    def run(*args):
        out = subprocess.run(["exiftool", "-j", "-n", "-a", "-G1", *args, *files], capture_output=True, text=True, check=True)
        return {r["SourceFile"]: r for r in json.loads(out.stdout)}

    by_file = run()
    validation = run("-validate", "-warning")
    for case, path in zip(cases, files, strict=True):
        tags, exp = by_file[path], case["expected"]
        # -n prints the validation as "errors warnings minor-warnings".
        assert validation[path]["ExifTool:Validate"] == "0 0 0", (case["name"], validation[path].get("ExifTool:Warning"))
        assert tags["Composite:GPSLatitude"] == pytest.approx(exp["latitude_deg"], abs=1e-8)
        assert tags["Composite:GPSLongitude"] == pytest.approx(exp["longitude_deg"], abs=1e-8)
        assert tags["GPS:GPSAltitudeRef"] == exp["gps_altitude_ref"]
        assert tags["GPS:GPSAltitude"] == pytest.approx(abs(exp["altitude_m"]), abs=5e-4)
        assert tags["GPS:GPSImgDirectionRef"] == "T"
        assert tags["GPS:GPSImgDirection"] == pytest.approx(exp["gps_img_direction_deg"], abs=1e-9)
        assert tags["GPS:GPSMapDatum"] == "WGS-84"
        assert tags["GPS:GPSHPositioningError"] == pytest.approx(exp["position_uncertainty_m"], abs=5e-4)
        assert tags["GPS:GPSVersionID"] == "2 3 0 0"
        assert tags["XMP-GPano:PoseHeadingDegrees"] == pytest.approx(exp["heading_deg"], abs=1e-9)
        assert tags["XMP-GPano:PosePitchDegrees"] == pytest.approx(exp["pitch_deg"], abs=1e-9)
        assert tags["XMP-GPano:PoseRollDegrees"] == pytest.approx(exp["roll_deg"], abs=1e-9)
        assert tags["XMP-campata:Latitude"] == exp["latitude_deg"]
        assert float(tags["XMP-campata:CameraToEnuQw"]) == pytest.approx(exp["q_cameraToEnu"]["w"], abs=1e-15)
        assert tags["XMP-campata:RegistrationMode"] == exp["registration_mode"]
        when = datetime.fromisoformat(exp["capture_time"].replace("Z", "+00:00"))
        assert tags["GPS:GPSDateStamp"] == when.strftime("%Y:%m:%d")


def test_pillow_getxmp_sees_the_campata_namespace(vectors_dir):
    with Image.open(vectors_dir / "image-pose" / "rtk-level-north.jpg") as image:
        xmp = image.getxmp()
    desc = xmp["xmpmeta"]["RDF"]["Description"]
    assert float(desc["Latitude"]) == 40.869190123456
    assert desc["RegistrationMode"] == "rtk"


def _shared(shared_data, rel):
    return require(shared_data / "images" / rel)


def test_a_dji_drone_photo_gives_gimbal_attitude_and_relative_altitude(shared_data):
    meta = _read(_shared(shared_data, "drone-dji-brighton-beach/DJI_0018.JPG"))
    pose = meta.pose
    assert pose.source == "drone-dji" and pose.registration_mode == "drone-gnss"
    # Values stated in the sample's PROVENANCE.md.
    assert pose.latitude_deg == pytest.approx(46.842607, abs=1e-6)
    assert pose.longitude_deg == pytest.approx(-91.99456, abs=1e-6)
    assert pose.altitude_m == pytest.approx(198.31)
    assert pose.relative_altitude_m == pytest.approx(39.80)
    assert (pose.heading_deg, pose.pitch_deg, pose.roll_deg) == pytest.approx((45.0, -89.9, 0.0))
    assert pose.position_uncertainty_m > 1.0
    # FC300S: 3.61 mm, 20 mm equivalent -> about 84 degrees across the long side.
    assert meta.intrinsics.hfov_deg == pytest.approx(math.degrees(2 * math.atan(18 / 20)), abs=1e-9)


def test_a_dji_photo_without_its_xmp_block_is_oriented_by_its_maker_notes_as_exiftool_reads_them(shared_data, tmp_path):
    source = _shared(shared_data, "drone-dji-brighton-beach/DJI_0018.JPG")
    with_xmp = _read(source).pose
    assert with_xmp.source == "drone-dji"
    assert not any("disagrees" in n for n in with_xmp.notes)  # its maker notes agree with the XMP block
    stripped = tmp_path / "DJI_0018_no_xmp.JPG"
    subprocess.run(["exiftool", "-q", "-XMP:all=", "-o", str(stripped), str(source)], check=True)
    tags = json.loads(subprocess.run(["exiftool", "-j", "-n", "-G1", "-DJI:all", str(stripped)],
                                     capture_output=True, text=True, check=True).stdout)[0]
    pose = _read(stripped).pose
    assert pose.source == "drone-dji-makernotes"
    assert pose.heading_deg == pytest.approx(tags["DJI:CameraYaw"] % 360.0, abs=1e-9)
    assert pose.pitch_deg == pytest.approx(tags["DJI:CameraPitch"], abs=1e-9)
    assert pose.roll_deg == pytest.approx(tags["DJI:CameraRoll"], abs=1e-9)
    assert tags["DJI:Yaw"] != tags["DJI:CameraYaw"]  # the airframe's yaw (46) is not the camera's (45)


def test_a_nadir_dji_photo_at_exactly_minus_90_keeps_its_yaw(shared_data):
    pose = _read(_shared(shared_data, "drone-dji-brighton-beach/DJI_0021.JPG")).pose
    assert pose.pitch_deg == pytest.approx(-90.0)
    assert pose.heading_deg == pytest.approx(45.0, abs=1e-9)


def test_a_phone_photo_with_true_heading_gets_heading_only_with_its_stated_error(shared_data):
    pose = _read(_shared(shared_data, "exif-gps-jpegs/exiftool-t-images/Apple.jpg")).pose
    assert pose.source == "exif-gps" and pose.orientation == "heading"
    assert pose.heading_reference == "true"
    assert pose.heading_deg == pytest.approx(342.0498753, abs=1e-7)  # exiftool -n: 342.0498753
    assert pose.position_uncertainty_m == pytest.approx(165.0)
    assert pose.tilt_uncertainty_deg >= 20.0 and pose.heading_uncertainty_deg >= 5.0


def test_a_magnetic_phone_heading_is_corrected_by_the_world_magnetic_model(shared_data):
    meta = _read(_shared(shared_data, "exif-gps-jpegs/ianare-exif-samples/HMD_Nokia_8.3_5G.jpg"))
    pose = meta.pose
    assert pose.heading_reference == "magnetic-corrected"
    declination = magnetic_declination_deg(pose.latitude_deg, pose.longitude_deg, 0.0, meta.captured_at)
    # Helsinki in 2022: declination about +10 deg east (NOAA WMM2020 calculator: 9.9 deg E).
    assert 9.0 < declination < 11.0
    assert pose.heading_deg == pytest.approx((56.0 + declination) % 360.0, abs=1e-9)


def test_a_photo_with_position_but_no_direction_is_located_without_orientation(shared_data):
    pose = _read(_shared(shared_data, "opensfm-berlin-gcp/images/01.jpg")).pose
    assert pose.orientation == "none" and pose.q_cameraToEnu is None
    assert pose.latitude_deg == pytest.approx(52.518917, abs=1e-6)
    assert pose.position_uncertainty_m == pytest.approx(25.0)  # GPSDOP 5 x 5 m


def test_gps_altitude_below_sea_level_is_negative(shared_data):
    pose = _read(_shared(shared_data, "exif-gps-jpegs/exiftool-t-images/GoPro.jpg")).pose
    assert pose.altitude_m == pytest.approx(-3.983)


def test_a_gpano_pose_with_gps_position_is_read():
    xmp = (
        b'<x:xmpmeta xmlns:x="adobe:ns:meta/"><rdf:RDF xmlns:rdf="http://www.w3.org/1999/02/22-rdf-syntax-ns#">'
        b'<rdf:Description rdf:about="" xmlns:GPano="http://ns.google.com/photos/1.0/panorama/">'
        b"<GPano:PoseHeadingDegrees>123.5</GPano:PoseHeadingDegrees><GPano:PosePitchDegrees>-10</GPano:PosePitchDegrees>"
        b"<GPano:PoseRollDegrees>2.5</GPano:PoseRollDegrees></rdf:Description></rdf:RDF></x:xmpmeta>"
    )
    data = jpeg_bytes(exif=gps_exif(), xmp=xmp)
    meta = read_metadata(Image.open(io.BytesIO(data)))
    pose = meta.pose
    assert pose.source == "gpano"
    assert (pose.heading_deg, pose.pitch_deg, pose.roll_deg) == pytest.approx((123.5, -10.0, 2.5))
    assert pose.latitude_deg == pytest.approx(40 + 52 / 60 + 9.12 / 3600)


def test_a_photo_without_metadata_has_no_pose_and_says_why():
    meta = read_metadata(Image.open(io.BytesIO(jpeg_bytes())))
    assert meta.pose is None and meta.pose_problem == "no position in the metadata"


def test_a_broken_gps_ifd_offset_leaves_the_photo_without_pose_but_readable():
    data = jpeg_bytes(exif=break_gps_pointer(gps_exif()))
    with pytest.warns(UserWarning):
        meta = read_metadata(Image.open(io.BytesIO(data)))
    assert meta.pose is None
    assert "GPS IFD" in meta.pose_problem
    assert meta.exif["ifd0"]["Make"] == "TestCam"


def test_gps_rationals_with_zero_denominators_are_invalid_not_nan():
    data = jpeg_bytes(exif=gps_exif(lat=((46, 0), (50, 1), (0, 1))))
    meta = read_metadata(Image.open(io.BytesIO(data)))
    assert meta.pose is None and "zero denominator" in meta.pose_problem
    assert meta.exif["gps"]["GPSLatitude"][0] is None


def test_latitude_91_is_invalid():
    data = jpeg_bytes(exif=gps_exif(lat=((91, 1), (0, 1), (0, 1))))
    meta = read_metadata(Image.open(io.BytesIO(data)))
    assert meta.pose is None and "latitude 91" in meta.pose_problem


def test_a_zero_denominator_in_the_heading_is_invalid():
    data = jpeg_bytes(exif=gps_exif(direction=(12, 0)))
    meta = read_metadata(Image.open(io.BytesIO(data)))
    assert meta.pose is None and "GPSImgDirection has a zero denominator" in meta.pose_problem


def test_the_gps_fix_time_alone_is_not_a_capture_time():
    import piexif

    data = jpeg_bytes(exif=gps_exif(extra={
        piexif.GPSIFD.GPSDateStamp: b"2026:12:14",
        piexif.GPSIFD.GPSTimeStamp: ((10, 1), (21, 1), (7250, 1000)),
    }))
    meta = read_metadata(Image.open(io.BytesIO(data)))
    assert meta.captured_at is None and meta.captured_at_source is None
    assert any("GPS fix time 2026-12-14T10:21:07.250000+00:00 is not used" in w for w in meta.warnings)


def _timed(exif_ifd: dict, ifd0: dict | None = None) -> bytes:
    import piexif

    return jpeg_bytes(exif=piexif.dump({"0th": ifd0 or {}, "Exif": exif_ifd}))


def test_date_time_original_with_offset_and_subseconds_is_the_utc_capture_time():
    import piexif

    meta = read_metadata(Image.open(io.BytesIO(_timed({
        piexif.ExifIFD.DateTimeOriginal: b"2026:12:14 11:21:07", piexif.ExifIFD.OffsetTimeOriginal: b"+01:00",
        piexif.ExifIFD.SubSecTimeOriginal: b"25", piexif.ExifIFD.DateTimeDigitized: b"2026:12:14 12:00:00"}))))
    assert meta.captured_at == datetime(2026, 12, 14, 10, 21, 7, 250000, tzinfo=UTC)
    assert meta.captured_at_source == "exif-original"


def test_date_time_digitized_stands_in_and_the_ifd0_modification_time_never_does():
    import piexif

    meta = read_metadata(Image.open(io.BytesIO(_timed(
        {piexif.ExifIFD.DateTimeDigitized: b"2026:12:14 11:21:07", piexif.ExifIFD.OffsetTimeDigitized: b"-03:30"},
        {piexif.ImageIFD.DateTime: b"2027:01:01 00:00:00"}))))
    assert meta.captured_at == datetime(2026, 12, 14, 14, 51, 7, tzinfo=UTC)
    assert meta.captured_at_source == "exif-digitized"
    only_modified = read_metadata(Image.open(io.BytesIO(_timed({}, {piexif.ImageIFD.DateTime: b"2027:01:01 00:00:00"}))))
    assert only_modified.captured_at is None


def test_a_time_without_zone_stays_local_and_malformed_times_are_not_truncated():
    import piexif

    naive = read_metadata(Image.open(io.BytesIO(_timed({piexif.ExifIFD.DateTimeOriginal: b"2026:12:14 11:21:07"}))))
    assert naive.captured_at == datetime(2026, 12, 14, 11, 21, 7) and naive.captured_at.tzinfo is None
    assert any("zone unknown" in w for w in naive.warnings)
    for text in (b"2026:12:14 11:21:07 extra", b"    :  :     :  :  ", b"0000:00:00 00:00:00", b"2026:13:14 11:21:07"):
        meta = read_metadata(Image.open(io.BytesIO(_timed({piexif.ExifIFD.DateTimeOriginal: text}))))
        assert meta.captured_at is None, text


def test_an_xmp_date_with_zone_is_used_when_exif_has_none():
    xmp = (b'<x:xmpmeta xmlns:x="adobe:ns:meta/"><rdf:RDF xmlns:rdf="http://www.w3.org/1999/02/22-rdf-syntax-ns#">'
           b'<rdf:Description rdf:about="" xmlns:xmp="http://ns.adobe.com/xap/1.0/" '
           b'xmp:CreateDate="2026-12-14T11:21:07.5+01:00"/></rdf:RDF></x:xmpmeta>')
    meta = read_metadata(Image.open(io.BytesIO(jpeg_bytes(xmp=xmp))))
    assert meta.captured_at == datetime(2026, 12, 14, 10, 21, 7, 500000, tzinfo=UTC)
    assert meta.captured_at_source == "xmp:xmp:CreateDate"


def test_a_zone_less_camera_time_takes_its_zone_from_the_utc_capture_time_the_pose_writer_added():
    import piexif

    xmp = (b'<x:xmpmeta xmlns:x="adobe:ns:meta/"><rdf:RDF xmlns:rdf="http://www.w3.org/1999/02/22-rdf-syntax-ns#">'
           b'<rdf:Description rdf:about="" xmlns:campata="https://w3id.org/campata/ns#" '
           b'campata:CaptureTime="2026-12-14T16:51:07.250Z"/></rdf:RDF></x:xmpmeta>')
    exif = piexif.dump({"Exif": {piexif.ExifIFD.DateTimeOriginal: b"2026:12:14 11:21:07"}})
    meta = read_metadata(Image.open(io.BytesIO(jpeg_bytes(exif=exif, xmp=xmp))))
    # 11:21 local is 16:51 UTC: a zone 5 h 30 min behind UTC; the XMP instant gives the milliseconds.
    assert meta.captured_at == datetime(2026, 12, 14, 16, 51, 7, 250000, tzinfo=UTC)
    assert meta.captured_at_source == "exif-original+zone-of-xmp:campata:CaptureTime"
    elsewhere = xmp.replace(b"16:51:07.250Z", b"16:58:07.250Z")
    meta = read_metadata(Image.open(io.BytesIO(jpeg_bytes(exif=exif, xmp=elsewhere))))
    assert meta.captured_at == datetime(2026, 12, 14, 11, 21, 7)


def test_skydio_s_earlier_structure_written_as_attributes_is_read_like_the_resource_form():
    xmp = (b'<x:xmpmeta xmlns:x="adobe:ns:meta/"><rdf:RDF xmlns:rdf="http://www.w3.org/1999/02/22-rdf-syntax-ns#">'
           b'<rdf:Description rdf:about="" xmlns:drone-skydio="https://www.skydio.com/drone-skydio/1.0/">'
           b'<drone-skydio:CameraOrientationNED drone-skydio:Pitch="-7.468572" drone-skydio:Roll="0.186841" '
           b'drone-skydio:Yaw="127.444323"/></rdf:Description></rdf:RDF></x:xmpmeta>')
    pose = read_metadata(Image.open(io.BytesIO(jpeg_bytes(exif=gps_exif(), xmp=xmp)))).pose
    assert pose.source == "drone-skydio"
    assert (pose.heading_deg, pose.pitch_deg, pose.roll_deg) == (127.444323, -7.468572, 0.186841)


def test_a_campata_pose_has_precedence_over_the_drone_block_it_disagrees_with_and_says_so():
    from campata.images.orientation import quaternion_from_hpr

    from .conftest import campata_xmp

    q = quaternion_from_hpr(45.25, -62.5, 1.75)
    xmp = campata_xmp(46.8426, -91.9945, 198.4, q).replace(
        b'<rdf:Description rdf:about=""',
        b'<rdf:Description rdf:about="" xmlns:drone-dji="http://www.dji.com/drone-dji/1.0/" '
        b'drone-dji:GimbalYawDegree="+45.00" drone-dji:GimbalPitchDegree="-89.90" drone-dji:GimbalRollDegree="+0.00"')
    pose = read_metadata(Image.open(io.BytesIO(jpeg_bytes(xmp=xmp)))).pose
    assert pose.source == "campata-xmp" and pose.pitch_deg == pytest.approx(-62.5)
    assert any(n.startswith("drone-dji disagrees with campata-xmp by 27.") for n in pose.notes), pose.notes
    agreeing = campata_xmp(46.8426, -91.9945, 198.4, quaternion_from_hpr(45.0, -89.9, 0.0)).replace(
        b'<rdf:Description rdf:about=""',
        b'<rdf:Description rdf:about="" xmlns:drone-dji="http://www.dji.com/drone-dji/1.0/" '
        b'drone-dji:GimbalYawDegree="+45.00" drone-dji:GimbalPitchDegree="-89.90"')
    assert read_metadata(Image.open(io.BytesIO(jpeg_bytes(xmp=agreeing)))).pose.notes == ()


def test_the_camera_s_own_metadata_survives_the_client_writer_s_merge(vectors_dir):
    """The case camera-merged: the TypeScript writer merged a pose into a drone camera's JPEG; exiftool
    finds every tag of the camera's unchanged, and the reader takes the Campata pose over the gimbal."""
    case = next(c for c in _cases(vectors_dir) if c["name"] == "camera-merged")
    folder = vectors_dir / "image-pose"
    out = subprocess.run(["exiftool", "-j", "-a", "-G1", "-n", "-b", str(folder / case["base"]), str(folder / case["file"])],
                         capture_output=True, text=True, check=True)
    before, after = json.loads(out.stdout)
    pose_groups = ("SourceFile", "System:", "File:", "GPS:", "XMP-GPano:", "XMP-campata:", "Composite:GPS", "ExifTool:")
    kept = {k: v for k, v in before.items() if not k.startswith(pose_groups)}
    assert {k: after.get(k) for k in kept} == kept
    for tag in ("IFD0:Make", "ExifIFD:ExposureTime", "IFD1:ThumbnailImage", "ICC-header:ProfileCMMType",
                "XMP-drone-dji:GimbalYawDegree", "ExifIFD:DateTimeOriginal"):
        assert tag in kept
    meta = _read(folder / case["file"])
    assert meta.pose.source == "campata-xmp" and meta.make == "DJI"
    assert meta.pose.notes == ()  # the gimbal block (12.3, -35.0, 0.0) agrees within half a degree
    assert meta.captured_at_source == "exif-original+zone-of-xmp:campata:CaptureTime"


def test_a_dji_rtk_receiver_s_own_deviations_are_the_uncertainty_even_without_a_fixed_solution():
    xmp = (b'<x:xmpmeta xmlns:x="adobe:ns:meta/"><rdf:RDF xmlns:rdf="http://www.w3.org/1999/02/22-rdf-syntax-ns#">'
           b'<rdf:Description rdf:about="DJI Meta Data" xmlns:drone-dji="http://www.dji.com/drone-dji/1.0/" '
           b'drone-dji:GimbalYawDegree="+10.00" drone-dji:GimbalPitchDegree="-45.00" drone-dji:RtkFlag="16" '
           b'drone-dji:RtkStdLon="2.70368" drone-dji:RtkStdLat="1.53912" drone-dji:RtkStdHgt="3.68277"/>'
           b'</rdf:RDF></x:xmpmeta>')
    pose = read_metadata(Image.open(io.BytesIO(jpeg_bytes(exif=gps_exif(), xmp=xmp)))).pose
    assert pose.registration_mode == "drone-gnss"
    assert pose.position_uncertainty_m == pytest.approx(math.hypot(2.70368, 1.53912), abs=1e-12)
    assert pose.vertical_uncertainty_m == 3.68277


@pytest.mark.parametrize("orientation,shown", [
    (1, lambda u, v, w, h: (u, v)), (3, lambda u, v, w, h: (w - u, h - v)),
    (6, lambda u, v, w, h: (h - v, u)), (8, lambda u, v, w, h: (v, w - u)),
])
def test_a_campata_pose_of_a_turned_camera_jpeg_sees_each_pixel_along_the_same_ray_when_shown_upright(orientation, shown):
    """The Campata pose and intrinsics describe the image as stored (a camera's JPEG keeps its Exif
    Orientation when the pose is merged in); the reader gives them for the image as shown. A stored
    pixel's ray through the written pose must be the ray of the same pixel where the viewer shows it
    (TIFF 6.0 Orientation: 3 turns by 180 deg, 6 by 90 deg clockwise, 8 counter-clockwise)."""
    import numpy as np
    import piexif

    from campata.images.orientation import matrix_from_quaternion, quaternion_from_hpr

    from .conftest import campata_xmp

    w, h, fx, fy, cx, cy = 64, 48, 50.0, 52.0, 30.5, 21.0
    q = quaternion_from_hpr(33.0, -12.0, 4.0)
    xmp = _with_intrinsics(campata_xmp(40.8692, 14.2574, 20.0, q), fx, fy, cx, cy)
    exif = piexif.dump({"0th": {piexif.ImageIFD.Orientation: orientation}})
    meta = read_metadata(Image.open(io.BytesIO(jpeg_bytes(size=(w, h), exif=exif, xmp=xmp))))
    k, r_shown = meta.intrinsics, matrix_from_quaternion(meta.pose.q_cameraToEnu)
    r_stored = matrix_from_quaternion(q)
    for u, v in ((0.0, 0.0), (64.0, 0.0), (10.5, 40.25), (30.5, 21.0)):
        stored_ray = r_stored @ np.array([(u - cx) / fx, -(v - cy) / fy, -1.0])
        us, vs = shown(u, v, w, h)
        shown_ray = r_shown @ np.array([(us - k.cx_px) / k.fx_px, -(vs - k.cy_px) / k.fy_px, -1.0])
        assert shown_ray == pytest.approx(stored_ray, abs=1e-12)
    assert (k.width_px, k.height_px) == ((h, w) if orientation in (6, 8) else (w, h))


def _with_intrinsics(xmp: bytes, fx: float, fy: float, cx: float, cy: float) -> bytes:
    import re

    for name, value in (("Fx", fx), ("Fy", fy), ("Cx", cx), ("Cy", cy)):
        xmp = re.sub(rf'campata:{name}="[^"]*"'.encode(), f'campata:{name}="{value!r}"'.encode(), xmp)
    return xmp


def _with_offset(xmp: bytes, t, q, source="calibrated", uncertainty=0.002, drop=()) -> bytes:
    attrs = {
        "campata:CameraInViewerX": repr(t[0]), "campata:CameraInViewerY": repr(t[1]), "campata:CameraInViewerZ": repr(t[2]),
        "campata:CameraToViewerQx": repr(q["x"]), "campata:CameraToViewerQy": repr(q["y"]),
        "campata:CameraToViewerQz": repr(q["z"]), "campata:CameraToViewerQw": repr(q["w"]),
        "campata:CameraOffsetSource": source, "campata:CameraOffsetUncertaintyM": repr(uncertainty),
    }
    body = "".join(f' {k}="{v}"' for k, v in attrs.items() if k.split(":")[1] not in drop)
    return xmp.replace(b"/></rdf:RDF>", body.encode() + b"/></rdf:RDF>")


@pytest.mark.parametrize("drop,source,uncertainty,why", [
    (("CameraOffsetSource",), "calibrated", 0.002, "without CameraOffsetSource"),
    (("CameraToViewerQw", "CameraInViewerZ"), "calibrated", 0.002, "without CameraInViewerZ, CameraToViewerQw"),
    ((), "guessed", 0.002, "source 'guessed' is none of"),
    ((), "assumed", -0.01, "non-negative camera offset uncertainty"),
])
def test_a_camera_offset_stated_in_part_or_out_of_range_leaves_the_photo_unregistered_and_says_why(drop, source, uncertainty, why):
    from campata.images.orientation import quaternion_from_hpr

    from .conftest import campata_xmp

    xmp = _with_offset(campata_xmp(40.8692, 14.2574, 20.0, quaternion_from_hpr(33.0, -12.0, 4.0)),
                       (0.01, -0.03, 0.0), {"x": 0.0, "y": 0.0, "z": 0.0, "w": 1.0}, source, uncertainty, drop)
    meta = read_metadata(Image.open(io.BytesIO(jpeg_bytes(xmp=xmp))))
    assert meta.pose is None
    assert why in meta.pose_problem


@pytest.mark.parametrize("orientation", [3, 6, 8])
def test_a_turned_camera_jpeg_s_offset_turns_with_its_camera_frame_so_the_viewer_pose_stays(orientation):
    """q_viewerToEnu = q_cameraToEnu * conj(q_cameraToViewer) (format.py, "Camera offset") is the
    same whether the reader gives the camera frame of the image as stored or as shown."""
    import piexif

    from campata.images.orientation import matrix_from_quaternion, quaternion_from_hpr

    from .conftest import campata_xmp

    xmp = _with_offset(campata_xmp(40.8692, 14.2574, 20.0, quaternion_from_hpr(33.0, -12.0, 4.0)),
                       (0.0125, -0.034, 0.0045), quaternion_from_hpr(2.0, 1.0, -3.0))
    stored = read_metadata(Image.open(io.BytesIO(jpeg_bytes(xmp=xmp)))).pose
    exif = piexif.dump({"0th": {piexif.ImageIFD.Orientation: orientation}})
    shown = read_metadata(Image.open(io.BytesIO(jpeg_bytes(exif=exif, xmp=xmp)))).pose
    viewer = [matrix_from_quaternion(p.q_cameraToEnu) @ matrix_from_quaternion(p.camera_offset.q_cameraToViewer).T
              for p in (stored, shown)]
    assert viewer[1] == pytest.approx(viewer[0], abs=1e-12)
    assert matrix_from_quaternion(shown.q_cameraToEnu) != pytest.approx(matrix_from_quaternion(stored.q_cameraToEnu), abs=1e-3)
    assert shown.camera_offset.t_cameraInViewer_m == stored.camera_offset.t_cameraInViewer_m


def test_a_parrot_photo_without_its_exif_gps_ifd_takes_the_position_its_xmp_states():
    xmp = (b'<x:xmpmeta xmlns:x="adobe:ns:meta/"><rdf:RDF xmlns:rdf="http://www.w3.org/1999/02/22-rdf-syntax-ns#">'
           b'<rdf:Description rdf:about="" xmlns:exif="http://ns.adobe.com/exif/1.0/" '
           b'xmlns:drone-parrot="http://www.parrot.com/drone-parrot/1.0/" '
           b'exif:GPSLatitude="48,21.1367729995753N" exif:GPSLongitude="2,49.15540455031244E" '
           b'drone-parrot:CameraYawDegree="146.848038" drone-parrot:CameraPitchDegree="-51.988888"/>'
           b'</rdf:RDF></x:xmpmeta>')
    pose = read_metadata(Image.open(io.BytesIO(jpeg_bytes(xmp=xmp)))).pose
    assert pose.source == "drone-parrot"
    assert (pose.latitude_deg, pose.longitude_deg) == pytest.approx(
        (48 + 21.1367729995753 / 60, 2 + 49.15540455031244 / 60), abs=1e-12)


def test_a_vendor_block_with_an_impossible_pitch_is_skipped_with_a_warning():
    xmp = (b'<x:xmpmeta xmlns:x="adobe:ns:meta/"><rdf:RDF xmlns:rdf="http://www.w3.org/1999/02/22-rdf-syntax-ns#">'
           b'<rdf:Description rdf:about="" xmlns:drone-dji="http://www.dji.com/drone-dji/1.0/" '
           b'xmlns:drone-parrot="http://www.parrot.com/drone-parrot/1.0/" drone-dji:GimbalYawDegree="10" '
           b'drone-dji:GimbalPitchDegree="-120" drone-parrot:CameraYawDegree="12" '
           b'drone-parrot:CameraPitchDegree="-40"/></rdf:RDF></x:xmpmeta>')
    meta = read_metadata(Image.open(io.BytesIO(jpeg_bytes(exif=gps_exif(), xmp=xmp))))
    assert meta.pose.source == "drone-parrot" and meta.pose.pitch_deg == -40.0
    assert any("drone-dji pitch -120 is outside" in w for w in meta.warnings)


def test_a_zero_gps_altitude_is_kept_when_a_vertical_accuracy_stands_behind_it():
    xmp = (b'<x:xmpmeta xmlns:x="adobe:ns:meta/"><rdf:RDF xmlns:rdf="http://www.w3.org/1999/02/22-rdf-syntax-ns#">'
           b'<rdf:Description rdf:about="" xmlns:drone-parrot="http://www.parrot.com/drone-parrot/1.0/" '
           b'xmlns:Camera="http://pix4d.com/camera/1.0/" drone-parrot:CameraYawDegree="12" '
           b'drone-parrot:CameraPitchDegree="-40" Camera:GPSZAccuracy="3/4"/></rdf:RDF></x:xmpmeta>')
    stated = read_metadata(Image.open(io.BytesIO(jpeg_bytes(exif=gps_exif(alt=(0, 1)), xmp=xmp)))).pose
    assert stated.altitude_m == 0.0 and stated.vertical_uncertainty_m == 0.75
    phone = read_metadata(Image.open(io.BytesIO(jpeg_bytes(exif=gps_exif(alt=(0, 1)))))).pose
    assert phone.altitude_m is None and any("GPSAltitude 0" in n for n in phone.notes)


def test_a_portrait_phone_photo_gets_intrinsics_of_the_upright_image():
    import piexif

    exif = piexif.dump({"0th": {piexif.ImageIFD.Orientation: 6}, "Exif": {piexif.ExifIFD.FocalLengthIn35mmFilm: 26}})
    meta = read_metadata(Image.open(io.BytesIO(jpeg_bytes(size=(64, 48), exif=exif))))
    assert (meta.intrinsics.width_px, meta.intrinsics.height_px) == (48, 64)
    # 26 mm equivalent across the long side (now the height): vertical field of view 69.4 degrees.
    assert meta.intrinsics.vfov_deg == pytest.approx(math.degrees(2 * math.atan(18 / 26)), abs=1e-9)
