"""Write image-pose/vendors.json and image-pose/vendors/*.jpg: third-party photos as drone and phone
vendors lay out their metadata, with the pose, field of view and capture time a reader must get.

Each case writes the tags of one vendor's published layout (the provenance of each layout and of the
values is stated in the case), on a 64 x 48 JPEG encoded by Pillow; EXIF by piexif. The expected
values follow from the vendor's documented convention, not from Campata's reader:

- camera attitude in NED (DJI gimbal, Skydio CameraOrientationNED, Parrot drone-parrot): heading =
  yaw mod 360, pitch and roll as written;
- Pix4D Camera:Yaw/Pitch/Roll (a body carrying a nadir camera, pitch 0 = nadir): the optical axis
  and the image's top edge are rotated here as vectors in NED by the body's yaw-pitch-roll, and
  heading, pitch and roll are read off those two vectors (azimuth and elevation of the axis; roll
  from where the top edge points), a different route from the reader's matrix decomposition.

Who reads them: tests/backend/images/test_vendor_vectors.py (the Python reader, and exiftool as an
independent reader of the same tags).

Run: .venv/bin/python tests/vectors/generate_vendor_pose.py  (rewrites the files)
"""

from __future__ import annotations

import io
import json
import math
from fractions import Fraction
from pathlib import Path

import numpy as np
import piexif
from PIL import Image
from PIL.TiffImagePlugin import IFDRational

HERE = Path(__file__).parent / "image-pose"
OUT_JSON = HERE / "vendors.json"
OUT_DIR = HERE / "vendors"

RDF = "http://www.w3.org/1999/02/22-rdf-syntax-ns#"


def _packet(description_attrs: str, body: str = "", about: str = "") -> bytes:
    return (
        '<?xpacket begin="\ufeff" id="W5M0MpCehiHzreSzNTczkc9d"?>\n'
        '<x:xmpmeta xmlns:x="adobe:ns:meta/">\n'
        f' <rdf:RDF xmlns:rdf="{RDF}">\n'
        f'  <rdf:Description rdf:about="{about}" {description_attrs}>{body}</rdf:Description>\n'
        " </rdf:RDF>\n</x:xmpmeta>\n"
        '<?xpacket end="w"?>'
    ).encode()


def _rat(value: float, den: int = 1_000_000) -> tuple[int, int]:
    return (round(abs(value) * den), den)


def _dms(value: float) -> tuple[tuple[int, int], ...]:
    value = abs(value)
    d = int(value)
    m = int((value - d) * 60)
    s = (value - d - m / 60) * 3600
    return ((d, 1), (m, 1), _rat(s, 10_000))


def _gps(lat: float, lon: float, alt: float | None, extra: dict | None = None) -> dict:
    gps = {
        piexif.GPSIFD.GPSVersionID: (2, 3, 0, 0),
        piexif.GPSIFD.GPSLatitudeRef: b"N" if lat >= 0 else b"S",
        piexif.GPSIFD.GPSLatitude: _dms(lat),
        piexif.GPSIFD.GPSLongitudeRef: b"E" if lon >= 0 else b"W",
        piexif.GPSIFD.GPSLongitude: _dms(lon),
    }
    if alt is not None:
        gps[piexif.GPSIFD.GPSAltitudeRef] = 0 if alt >= 0 else 1
        gps[piexif.GPSIFD.GPSAltitude] = _rat(alt, 1000)
    gps.update(extra or {})
    return gps


def _value(v):
    """piexif-style values (tag numbers from piexif's tables) to what Pillow's Exif writer takes."""
    if isinstance(v, bytes):
        return v.decode("ascii")
    if isinstance(v, tuple) and len(v) == 2 and all(isinstance(x, int) for x in v):
        return IFDRational(*v)
    if isinstance(v, tuple) and v and isinstance(v[0], tuple):
        return tuple(IFDRational(*x) for x in v)
    if isinstance(v, tuple):
        return bytes(v)
    return v


def _exif_bytes(exif: dict) -> bytes:
    """The Exif APP1 payload by Pillow's writer, which lays the IFDs out cleanly (piexif's layout
    makes exiftool -validate report values overlapping their IFD)."""
    out = Image.Exif()
    for tag, v in exif.get("0th", {}).items():
        out[tag] = _value(v)
    for pointer, key in ((0x8769, "Exif"), (0x8825, "GPS")):
        if exif.get(key):
            ifd = out.get_ifd(pointer)
            for tag, v in exif[key].items():
                ifd[tag] = bytes([v]) if tag == piexif.GPSIFD.GPSAltitudeRef else _value(v)
    return out.tobytes()


def _jpeg(seed: int, exif: dict, xmp: bytes | None) -> bytes:
    image = Image.new("RGB", (64, 48), (40 + seed * 23 % 200, 90, 160))
    for x in range(0, 64, 8):
        image.putpixel((x, x * 3 // 4), (255, 255, 255))
    out = io.BytesIO()
    kwargs = {"quality": 85, "exif": _exif_bytes(exif)}
    if xmp is not None:
        kwargs["xmp"] = xmp
    image.save(out, format="JPEG", **kwargs)
    return out.getvalue()


# ---- expected angles of a Pix4D body attitude, from vectors -----------------------------------

def _euler_ned(yaw: float, pitch: float, roll: float) -> np.ndarray:
    """NED <- body for a z-y-x (yaw, pitch, roll) sequence (Pix4D article 202558969)."""
    y, p, r = (math.radians(v) for v in (yaw, pitch, roll))
    rz = np.array([[math.cos(y), -math.sin(y), 0], [math.sin(y), math.cos(y), 0], [0, 0, 1]])
    ry = np.array([[math.cos(p), 0, math.sin(p)], [0, 1, 0], [-math.sin(p), 0, math.cos(p)]])
    rx = np.array([[1, 0, 0], [0, math.cos(r), -math.sin(r)], [0, math.sin(r), math.cos(r)]])
    return rz @ ry @ rx


def pix4d_expected(yaw: float, pitch: float, roll: float) -> dict:
    """Heading, pitch, roll of the camera: optical axis = body down, image top = body front."""
    r = _euler_ned(yaw, pitch, roll)
    axis_ned = r @ np.array([0.0, 0.0, 1.0])
    top_ned = r @ np.array([1.0, 0.0, 0.0])
    north, east, down = axis_ned
    heading = math.degrees(math.atan2(east, north)) % 360.0
    elevation = math.degrees(math.asin(max(-1.0, min(1.0, -down))))
    # Roll 0 puts the image top along "up" tilted toward the view: u0 = (axis x up) x axis.
    up_ned = np.array([0.0, 0.0, -1.0])
    right0 = np.cross(axis_ned, up_ned)
    right0 /= np.linalg.norm(right0)
    top0 = np.cross(right0, axis_ned)
    # Clockwise seen from behind (looking along the axis) is positive: the top moves toward right0.
    roll_out = math.degrees(math.atan2(float(np.dot(top_ned, right0)), float(np.dot(top_ned, top0))))
    return {"heading_deg": heading, "pitch_deg": elevation, "roll_deg": roll_out}


def _fov(f_px: float, size_px: int) -> float:
    return math.degrees(2 * math.atan(size_px / (2 * f_px)))


# ---- the cases ----------------------------------------------------------------------------------

def cases() -> list[dict]:
    out = []

    # DJI FC300S (Phantom 3), the layout and values of the public sample DJI_0018.JPG of
    # github.com/pierotofy/drone_dataset_brighton_beach (commit 9506a9bf, BSD-2-Clause): drone-dji
    # attributes with explicit signs, AbsoluteAltitude and RelativeAltitude.
    out.append({
        "name": "dji-fc300s-brighton-beach",
        "vendor": "DJI",
        "provenance": "tag layout and values of DJI_0018.JPG, pierotofy/drone_dataset_brighton_beach@9506a9bf "
                      "(shared sample data images/drone-dji-brighton-beach/PROVENANCE.md); exiftool's XMP-drone-dji table",
        "convention": "drone-dji Gimbal*Degree: the gimbal (camera) attitude in NED, pitch 0 at the horizon, "
                      "-90 at nadir; Flight*Degree is the airframe and is not used",
        "exif": {"0th": {piexif.ImageIFD.Make: b"DJI", piexif.ImageIFD.Model: b"FC300S"},
                 "Exif": {piexif.ExifIFD.DateTimeOriginal: b"2017:08:10 14:33:46",
                          piexif.ExifIFD.FocalLength: (361, 100), piexif.ExifIFD.FocalLengthIn35mmFilm: 20},
                 "GPS": _gps(46.842607, -91.99456, 198.31)},
        "xmp": _packet(
            'xmlns:drone-dji="http://www.dji.com/drone-dji/1.0/" drone-dji:AbsoluteAltitude="+198.31" '
            'drone-dji:RelativeAltitude="+39.80" drone-dji:GimbalRollDegree="+0.00" '
            'drone-dji:GimbalYawDegree="+45.00" drone-dji:GimbalPitchDegree="-89.90" '
            'drone-dji:FlightRollDegree="+3.00" drone-dji:FlightYawDegree="+46.00" '
            'drone-dji:FlightPitchDegree="+1.80"', about="DJI Meta Data"),
        "exiftool": {"XMP-drone-dji:GimbalYawDegree": 45.0, "XMP-drone-dji:GimbalPitchDegree": -89.9,
                     "XMP-drone-dji:GimbalRollDegree": 0.0, "XMP-drone-dji:RelativeAltitude": 39.8},
        "expected": {"source": "drone-dji", "heading_deg": 45.0, "pitch_deg": -89.9, "roll_deg": 0.0,
                     "altitude_m": 198.31, "relative_altitude_m": 39.8,
                     "hfov_deg": math.degrees(2 * math.atan(18 / 20)), "intrinsics_source": "exif-focal-35mm",
                     "captured_at": "2017-08-10T14:33:46", "zone_known": False,
                     "registration_mode": "drone-gnss"},
    })

    # DJI Enterprise RTK layout (RtkFlag, RtkStdLon/Lat/Hgt, CalibratedFocalLength and optical
    # centre in pixels, exiftool's XMP-drone-dji table), an oblique gimbal with a negative yaw and a
    # narrow (thermal-like) calibrated field of view.
    f_px = 32 / math.tan(math.radians(16.0))
    out.append({
        "name": "dji-rtk-oblique-narrow",
        "vendor": "DJI",
        "provenance": "tag names of exiftool's XMP-drone-dji table (RtkFlag, RtkStd*, Calibrated*); values chosen",
        "convention": "GimbalYawDegree in (-180, 180]: -120.5 is heading 239.5; RtkFlag 50 = RTK fixed; "
                      "CalibratedFocalLength and CalibratedOpticalCenterX/Y in pixels of the image",
        "exif": {"0th": {piexif.ImageIFD.Make: b"DJI", piexif.ImageIFD.Model: b"M3T"},
                 "Exif": {piexif.ExifIFD.DateTimeOriginal: b"2026:03:02 09:15:30",
                          piexif.ExifIFD.OffsetTimeOriginal: b"+01:00",
                          piexif.ExifIFD.SubSecTimeOriginal: b"40"},
                 "GPS": _gps(40.869191, 14.257412, 61.25)},
        "xmp": _packet(
            'xmlns:drone-dji="http://www.dji.com/drone-dji/1.0/" drone-dji:AbsoluteAltitude="+61.250" '
            'drone-dji:RelativeAltitude="+24.100" drone-dji:GimbalRollDegree="+0.00" '
            'drone-dji:GimbalYawDegree="-120.50" drone-dji:GimbalPitchDegree="-30.00" '
            'drone-dji:RtkFlag="50" drone-dji:RtkStdLon="0.01200" drone-dji:RtkStdLat="0.01600" '
            'drone-dji:RtkStdHgt="0.02500" '
            f'drone-dji:CalibratedFocalLength="{f_px:.6f}" drone-dji:CalibratedOpticalCenterX="32.000000" '
            'drone-dji:CalibratedOpticalCenterY="24.000000"', about="DJI Meta Data"),
        "exiftool": {"XMP-drone-dji:GimbalYawDegree": -120.5, "XMP-drone-dji:RtkFlag": 50,
                     "XMP-drone-dji:CalibratedFocalLength": round(f_px, 6)},
        "expected": {"source": "drone-dji", "heading_deg": 239.5, "pitch_deg": -30.0, "roll_deg": 0.0,
                     "altitude_m": 61.25, "relative_altitude_m": 24.1, "registration_mode": "drone-rtk",
                     "position_uncertainty_m": math.hypot(0.012, 0.016), "vertical_uncertainty_m": 0.025,
                     "hfov_deg": _fov(round(f_px, 6), 64), "intrinsics_source": "drone-dji-calibrated",
                     "captured_at": "2026-03-02T08:15:30.400Z", "zone_known": True},
    })

    # Skydio: the drone-skydio structures CameraOrientationNED / CameraOrientationFLU {Yaw, Pitch,
    # Roll} (rdf:parseType="Resource" children), Latitude/Longitude/AbsoluteAltitude/RelativeAltitude
    # and CalibratedFocalLength/CalibratedOpticalCenter {X, Y} in pixels, as read by exiftool
    # (CameraOrientationNEDYaw ...) and by OpenAthena's Skydio parser.
    out.append({
        "name": "skydio-ned",
        "vendor": "Skydio",
        "provenance": "drone-skydio namespace https://www.skydio.com/drone-skydio/1.0/ and structure names as "
                      "exiftool flattens them (CameraOrientationNEDYaw); values chosen",
        "convention": "CameraOrientationNED: camera attitude in NED, pitch negative below the horizon; "
                      "CameraOrientationFLU is relative to the take-off frame and never gives a heading",
        "exif": {"0th": {piexif.ImageIFD.Make: b"Skydio", piexif.ImageIFD.Model: b"X10"},
                 "Exif": {piexif.ExifIFD.DateTimeOriginal: b"2025:11:20 16:02:11",
                          piexif.ExifIFD.OffsetTimeOriginal: b"-08:00"},
                 "GPS": _gps(37.532911, -122.335103, 48.6)},
        "xmp": _packet(
            'xmlns:drone-skydio="https://www.skydio.com/drone-skydio/1.0/" '
            'drone-skydio:AbsoluteAltitude="48.6" drone-skydio:RelativeAltitude="31.2" '
            'drone-skydio:Latitude="37.532911" drone-skydio:Longitude="-122.335103"',
            body=(
                '\n   <drone-skydio:CameraOrientationNED rdf:parseType="Resource">'
                "<drone-skydio:Yaw>-147.7</drone-skydio:Yaw><drone-skydio:Pitch>-25.0</drone-skydio:Pitch>"
                "<drone-skydio:Roll>1.5</drone-skydio:Roll></drone-skydio:CameraOrientationNED>"
                '\n   <drone-skydio:CameraOrientationFLU rdf:parseType="Resource">'
                "<drone-skydio:Yaw>63.0</drone-skydio:Yaw><drone-skydio:Pitch>-25.0</drone-skydio:Pitch>"
                "<drone-skydio:Roll>1.5</drone-skydio:Roll></drone-skydio:CameraOrientationFLU>"
                '\n   <drone-skydio:CalibratedFocalLength rdf:parseType="Resource">'
                "<drone-skydio:X>55.4</drone-skydio:X><drone-skydio:Y>55.6</drone-skydio:Y>"
                "</drone-skydio:CalibratedFocalLength>"
                '\n   <drone-skydio:CalibratedOpticalCenter rdf:parseType="Resource">'
                "<drone-skydio:X>31.8</drone-skydio:X><drone-skydio:Y>24.1</drone-skydio:Y>"
                "</drone-skydio:CalibratedOpticalCenter>\n  "
            )),
        "exiftool": {"XMP-drone-skydio:CameraOrientationNEDYaw": -147.7,
                     "XMP-drone-skydio:CameraOrientationNEDPitch": -25.0,
                     "XMP-drone-skydio:CameraOrientationNEDRoll": 1.5,
                     "XMP-drone-skydio:CameraOrientationFLUYaw": 63.0},
        "expected": {"source": "drone-skydio", "heading_deg": 212.3, "pitch_deg": -25.0, "roll_deg": 1.5,
                     "altitude_m": 48.6, "relative_altitude_m": 31.2, "hfov_deg": _fov(55.4, 64),
                     "vfov_deg": _fov(55.6, 48), "intrinsics_source": "drone-skydio-calibrated",
                     "captured_at": "2025-11-21T00:02:11.000Z", "zone_known": True},
    })

    # Parrot ANAFI Ai: the example values of Parrot's "Embedded Photo Metadata" tables
    # (groundsdk-tools photo-metadata documentation): drone-parrot Camera*Degree beside the Pix4D
    # Camera:Yaw/Pitch/Roll of the same shot, GPS accuracies as fractions, Exif times without an
    # offset and XMP times with one.
    lat = 48 + 21.1367729995753 / 60
    lon = 2 + 49.15540455031244 / 60
    alt = 4971569 / 65536
    out.append({
        "name": "parrot-anafi-ai",
        "vendor": "Parrot",
        "provenance": "Parrot, 'Embedded Photo Metadata' (ANAFI Ai, photo-metadata.rst of the groundsdk "
                      "documentation): every value is the table's own example",
        "convention": "drone-parrot:Camera*Degree 'in NED (north/east/down)'; Camera:Pitch of the same shot is "
                      "the Pix4D pitch (0 = nadir): 38.011101 = 90 - 51.988888 up to the drone's rounding",
        "exif": {"0th": {piexif.ImageIFD.Make: b"Parrot", piexif.ImageIFD.Model: b"ANAFI Ai"},
                 "Exif": {piexif.ExifIFD.DateTimeOriginal: b"2021:10:22 11:30:09",
                          piexif.ExifIFD.SubSecTimeOriginal: b"205",
                          piexif.ExifIFD.FocalLength: (527, 100), piexif.ExifIFD.FocalLengthIn35mmFilm: 28},
                 "GPS": _gps(lat, lon, None, {piexif.GPSIFD.GPSAltitudeRef: 0,
                                              piexif.GPSIFD.GPSAltitude: (4971569, 65536)})},
        "xmp": _packet(
            'xmlns:xmp="http://ns.adobe.com/xap/1.0/" xmlns:exif="http://ns.adobe.com/exif/1.0/" '
            'xmlns:Camera="http://pix4d.com/camera/1.0/" xmlns:drone-parrot="http://www.parrot.com/drone-parrot/1.0/" '
            'xmp:CreateDate="2021-10-22T11:30:09.205000+02:00" exif:DateTimeOriginal="2021-10-22T11:30:09.205000+02:00" '
            'Camera:GPSXYAccuracy="845389/2097152" Camera:GPSZAccuracy="5117051/8388608" '
            'Camera:Roll="-0.041258" Camera:Pitch="38.011101" Camera:Yaw="146.781036" '
            'Camera:AboveGroundAltitude="11485529/262144" '
            'drone-parrot:CameraRollDegree="-0.052789" drone-parrot:CameraPitchDegree="-51.988888" '
            'drone-parrot:CameraYawDegree="146.848038"'),
        "exiftool": {"XMP-drone-parrot:CameraYawDegree": 146.848038, "XMP-drone-parrot:CameraPitchDegree": -51.988888,
                     "XMP-drone-parrot:CameraRollDegree": -0.052789, "XMP-Camera:Pitch": 38.011101},
        "expected": {"source": "drone-parrot", "heading_deg": 146.848038, "pitch_deg": -51.988888,
                     "roll_deg": -0.052789, "altitude_m": alt, "relative_altitude_m": None,
                     "position_uncertainty_m": float(Fraction(845389, 2097152)),
                     "vertical_uncertainty_m": float(Fraction(5117051, 8388608)),
                     "captured_at": "2021-10-22T09:30:09.205Z", "zone_known": True,
                     "no_warning_contains": "disagrees"},
    })

    # Pix4D Camera:Yaw/Pitch/Roll alone, as Autel's earlier firmware writes it ('Autel Robotics Meta
    # Data'; OpenAthena: "Camera pitch 0 is down, 90 is forward"): an oblique view, and a nadir view
    # rolled by 10 degrees, whose optical axis swings to the west and whose image top stays North.
    for name, ypr in (("pix4d-camera-oblique", (300.0, 60.0, 0.0)), ("pix4d-camera-nadir-rolled", (0.0, 0.0, 10.0))):
        out.append({
            "name": name,
            "vendor": "Autel (earlier firmware) / Pix4D camera namespace",
            "provenance": "Pix4D camera namespace http://pix4d.com/camera/1.0/ (exiftool config_files/pix4d.config), "
                          "angle definitions of Pix4D support article 202558969; values chosen",
            "convention": "yaw 0 = image top to North at nadir; pitch 0 = nadir, 90 = forward; roll about the "
                          "body's front axis (the image top)",
            "exif": {"0th": {piexif.ImageIFD.Make: b"Autel Robotics", piexif.ImageIFD.Model: b"XT701"},
                     "Exif": {piexif.ExifIFD.DateTimeOriginal: b"2024:05:06 10:11:12",
                              piexif.ExifIFD.OffsetTimeOriginal: b"+00:00"},
                     "GPS": _gps(45.46352, 9.18812, 170.4)},
            "xmp": _packet(
                'xmlns:Camera="http://pix4d.com/camera/1.0/" '
                f'Camera:Yaw="{ypr[0]}" Camera:Pitch="{ypr[1]}" Camera:Roll="{ypr[2]}"',
                about="Autel Robotics Meta Data"),
            "exiftool": {"XMP-Camera:Yaw": ypr[0], "XMP-Camera:Pitch": ypr[1], "XMP-Camera:Roll": ypr[2]},
            "expected": {"source": "pix4d-camera", **pix4d_expected(*ypr), "altitude_m": 170.4,
                         "captured_at": "2024-05-06T10:11:12.000Z", "zone_known": True},
        })

    # The DJI property names under another prefix and namespace, as Autel's later firmware writes
    # them (OpenAthena: "autel uses drone:tag instead of drone-dji:tag"). Autel publishes no
    # namespace URI; the reader matches the property names, so this URI is a placeholder.
    out.append({
        "name": "autel-drone-gimbal",
        "vendor": "Autel (later firmware)",
        "provenance": "property names of the DJI layout under a 'drone' prefix (OpenAthena's Autel parser); "
                      "namespace URI a placeholder (none published); values chosen",
        "convention": "as drone-dji: gimbal attitude in NED",
        "exif": {"0th": {piexif.ImageIFD.Make: b"Autel Robotics", piexif.ImageIFD.Model: b"XL720"},
                 "Exif": {piexif.ExifIFD.DateTimeOriginal: b"2024:05:06 10:11:12"},
                 "GPS": _gps(45.46352, 9.18812, 170.4)},
        "xmp": _packet(
            'xmlns:drone="http://example.invalid/autel-drone/1.0/" drone:GimbalYawDegree="95.3" '
            'drone:GimbalPitchDegree="-45.0" drone:GimbalRollDegree="0.0" drone:AbsoluteAltitude="171.0"',
            about="DJI Meta Data"),
        "exiftool": {},
        "expected": {"source": "drone-gimbal", "heading_deg": 95.3, "pitch_deg": -45.0, "roll_deg": 0.0,
                     "altitude_m": 171.0, "captured_at": "2024-05-06T10:11:12", "zone_known": False},
    })

    # Two blocks that disagree: DJI gimbal and a GPano pose 20 degrees apart in heading.
    out.append({
        "name": "dji-and-gpano-disagree",
        "vendor": "DJI + GPano",
        "provenance": "drone-dji as above; GPano PoseHeadingDegrees (Google photo sphere XMP); values chosen",
        "convention": "precedence: a vendor's camera block before GPano; a warning names both",
        "exif": {"0th": {piexif.ImageIFD.Make: b"DJI"}, "Exif": {}, "GPS": _gps(40.8692, 14.2574, 80.0)},
        "xmp": _packet(
            'xmlns:drone-dji="http://www.dji.com/drone-dji/1.0/" xmlns:GPano="http://ns.google.com/photos/1.0/panorama/" '
            'drone-dji:GimbalYawDegree="+10.00" drone-dji:GimbalPitchDegree="-20.00" drone-dji:GimbalRollDegree="+0.00" '
            'GPano:PoseHeadingDegrees="30.0" GPano:PosePitchDegrees="-20.0" GPano:PoseRollDegrees="0.0"'),
        "exiftool": {"XMP-GPano:PoseHeadingDegrees": 30.0},
        "expected": {"source": "drone-dji", "heading_deg": 10.0, "pitch_deg": -20.0, "roll_deg": 0.0,
                     "altitude_m": 80.0, "captured_at": None, "zone_known": False,
                     "warning_contains": "gpano disagrees with drone-dji"},
    })

    # Phones: GPSAltitude exactly 0 without a vertical fix; a GPS fix three days older than the photo;
    # a malformed GPSDateStamp.
    out.append({
        "name": "phone-zero-altitude-stale-gps-fix",
        "vendor": "phone",
        "provenance": "Exif 2.32 GPS IFD and OffsetTimeOriginal; values chosen",
        "convention": "GPSAltitude 0 with no vertical accuracy is no altitude; the GPS time is the last fix's",
        "exif": {"0th": {piexif.ImageIFD.Make: b"Phone", piexif.ImageIFD.DateTime: b"2026:12:20 08:00:00"},
                 "Exif": {piexif.ExifIFD.DateTimeOriginal: b"2026:12:14 11:21:07",
                          piexif.ExifIFD.OffsetTimeOriginal: b"+01:00", piexif.ExifIFD.SubSecTimeOriginal: b"250"},
                 "GPS": _gps(40.8692, 14.2574, 0.0, {
                     piexif.GPSIFD.GPSImgDirectionRef: b"T", piexif.GPSIFD.GPSImgDirection: (12050, 100),
                     piexif.GPSIFD.GPSDateStamp: b"2026:12:11",
                     piexif.GPSIFD.GPSTimeStamp: ((7, 1), (2, 1), (0, 1))})},
        "xmp": None,
        "exiftool": {"GPS:GPSAltitude": 0, "GPS:GPSDateStamp": "2026:12:11"},
        "expected": {"source": "exif-gps", "heading_deg": 120.5, "pitch_deg": 0.0, "roll_deg": 0.0,
                     "altitude_m": None, "captured_at": "2026-12-14T10:21:07.250Z", "zone_known": True,
                     "warning_contains": "GPS fix time is 3.1 days away"},
    })
    out.append({
        "name": "phone-malformed-gps-date-local-time",
        "vendor": "phone",
        "provenance": "Exif 2.32 GPSDateStamp (11 bytes, YYYY:MM:DD); values chosen",
        "convention": "a GPSDateStamp that is not YYYY:MM:DD is rejected, never truncated; a DateTimeOriginal "
                      "without offset is a local time with its zone unknown",
        "exif": {"0th": {piexif.ImageIFD.Make: b"Phone"},
                 "Exif": {piexif.ExifIFD.DateTimeOriginal: b"2026:12:14 11:21:07"},
                 "GPS": _gps(40.8692, 14.2574, 31.0, {
                     piexif.GPSIFD.GPSDateStamp: b"2026:12:1",
                     piexif.GPSIFD.GPSTimeStamp: ((10, 1), (21, 1), (7, 1))})},
        "xmp": None,
        "exiftool": {"GPS:GPSDateStamp": "2026:12:1"},
        "expected": {"source": "exif-gps", "heading_deg": None, "altitude_m": 31.0,
                     "captured_at": "2026-12-14T11:21:07", "zone_known": False,
                     "warning_contains": "GPSDateStamp '2026:12:1' is not a YYYY:MM:DD date"},
    })
    # DJI upward gimbal (the camera on top of the airframe, for the underside of a deck): CamReverse
    # and GimbalReverse set, as DJI's XMP writes them (0 or 1, exiftool's XMP-drone-dji table).
    out.append({
        "name": "dji-upward-gimbal-reversed",
        "vendor": "DJI",
        "provenance": "tag names of exiftool's XMP-drone-dji table (CamReverse, GimbalReverse); values chosen",
        "convention": "DJI documents no convention for the gimbal angles of a mount turned upside down: the block "
                      "gives no orientation, the photo is placed from its Exif GPS as one without a drone block",
        "exif": {"0th": {piexif.ImageIFD.Make: b"DJI", piexif.ImageIFD.Model: b"ZH20T"}, "Exif": {},
                 "GPS": _gps(40.8692, 14.2574, 35.0)},
        "xmp": _packet(
            'xmlns:drone-dji="http://www.dji.com/drone-dji/1.0/" drone-dji:AbsoluteAltitude="+35.20" '
            'drone-dji:GimbalRollDegree="+0.00" drone-dji:GimbalYawDegree="+75.00" drone-dji:GimbalPitchDegree="+45.00" '
            'drone-dji:CamReverse="1" drone-dji:GimbalReverse="1"', about="DJI Meta Data"),
        "exiftool": {"XMP-drone-dji:CamReverse": 1, "XMP-drone-dji:GimbalReverse": 1},
        "expected": {"source": "exif-gps", "heading_deg": None, "altitude_m": 35.0, "captured_at": None,
                     "zone_known": False, "warning_contains": "CamReverse=1: the camera is mounted upside down"},
    })

    # Skydio X10: GPSAltitude above the WGS-84 ellipsoid (Skydio's "X10 RTK/PPK metadata overview":
    # "GPSAltitude: WGS84 ellipsoidal", GPSAltitudeRef "Set to 0 / ASL"; EXIF Model VT300-L_93 is the
    # VT300-L wide camera), here without an XMP AbsoluteAltitude. The position is the first of NGA's
    # EGM96 test points, whose geoid height NGA gives as -31.628 m (from the spherical harmonics).
    out.append({
        "name": "skydio-x10-ellipsoidal-gps-altitude",
        "vendor": "Skydio",
        "provenance": "Skydio X10 RTK/PPK metadata overview (EXIF Make Skydio, Model VT300-L_93, GPSAltitude WGS84 "
                      "ellipsoidal); position and N = -31.628 m: NGA's EGM96 test point 1; values chosen",
        "convention": "GPSAltitude 150 m above the ellipsoid is 150 - N = 181.628 m above sea level (EGM96)",
        "exif": {"0th": {piexif.ImageIFD.Make: b"Skydio", piexif.ImageIFD.Model: b"VT300-L_93"}, "Exif": {},
                 "GPS": _gps(38.6281550, -90.2208450, 150.0)},
        "xmp": _packet(
            'xmlns:drone-skydio="https://www.skydio.com/drone-skydio/1.0/"',
            body=('\n   <drone-skydio:CameraOrientationNED rdf:parseType="Resource">'
                  "<drone-skydio:Yaw>30.0</drone-skydio:Yaw><drone-skydio:Pitch>-40.0</drone-skydio:Pitch>"
                  "<drone-skydio:Roll>0.0</drone-skydio:Roll></drone-skydio:CameraOrientationNED>\n  ")),
        "exiftool": {"GPS:GPSAltitude": 150, "IFD0:Model": "VT300-L_93"},
        "expected": {"source": "drone-skydio", "heading_deg": 30.0, "pitch_deg": -40.0, "roll_deg": 0.0,
                     "altitude_m": 150.0 + 31.628, "altitude_tolerance_m": 0.1, "captured_at": None,
                     "zone_known": False, "warning_contains": "above the WGS-84 ellipsoid (Skydio X10 (VT300-L_93)"},
    })
    return out


def main() -> None:
    OUT_DIR.mkdir(exist_ok=True)
    doc = {
        "description": "Third-party photos in their vendors' metadata layouts (tests/vectors/generate_vendor_pose.py); "
                       "a reader must recover `expected`. Angles in Campata's convention "
                       "(backend/campata/images/orientation.py).",
        "tolerances": {"angle_deg": 1e-9, "fov_deg": 1e-9, "altitude_m": 1e-9, "uncertainty_m": 1e-12},
        "cases": [],
    }
    for i, case in enumerate(cases()):
        data = _jpeg(i, case.pop("exif"), case.pop("xmp"))
        (OUT_DIR / f"{case['name']}.jpg").write_bytes(data)
        case["file"] = f"vendors/{case['name']}.jpg"
        doc["cases"].append(case)
    OUT_JSON.write_text(json.dumps(doc, indent=2) + "\n")


if __name__ == "__main__":
    main()
