"""The pose reader: EXIF GPS IFD and XMP of a JPEG to a :class:`~campata.images.pose.CameraPose`.

Orientation sources, best first (the format is specified in :mod:`campata.images.format`; the
vendors' blocks and their sign conventions in :mod:`campata.images.vendors`):

1. the Campata XMP namespace (full camera-to-ENU quaternion, full-precision position, intrinsics,
   registration mode and uncertainty), written by Campata's AR page;
2. a drone vendor's camera block with the EXIF GPS position: DJI ``drone-dji`` gimbal angles,
   Skydio ``drone-skydio:CameraOrientationNED``, Parrot ``drone-parrot:Camera*Degree``, Pix4D
   ``Camera:Yaw/Pitch/Roll``, the DJI layout in another namespace (Autel), DJI's maker notes;
   ``source`` names it;
3. GPano PoseHeadingDegrees/PosePitchDegrees/PoseRollDegrees with the EXIF GPS position;
4. EXIF GPS (EXIF 2.32, section 4.6.6) with GPSImgDirection (a phone): heading only, true or
   magnetic (magnetic headings are corrected with the World Magnetic Model), larger uncertainty;
5. EXIF GPS position alone: orientation ``none``.

Where sources of rank 2-4 are present together and disagree (more than
:data:`campata.images.vendors.DISAGREEMENT_DEG`, or :data:`HEADING_DISAGREEMENT_DEG` for a compass
heading), the first is used and the pose's notes say which others disagreed and by how much.

Altitude: a GPSAltitude of exactly 0 with no vertical accuracy stated is no altitude (phones write 0
without a vertical fix); a drone's absolute altitude (AbsoluteAltitude, else GPSAltitude) and its
height above the take-off point (RelativeAltitude) are kept apart, never one for the other.

Capture time: :mod:`campata.images.capture_time` (GPS time only as a cross-check, never the file
time, naive local times kept naive).

A photo without a usable position yields ``pose=None`` and a ``pose_problem`` saying why: such photos
are kept (the scene's inbox), never dropped. Corrupt metadata never raises out of :func:`read_metadata`.
"""

from __future__ import annotations

import base64
import math
import re
from dataclasses import dataclass, replace
from datetime import UTC, datetime

import numpy as np
from PIL import ExifTags, Image, TiffImagePlugin

from campata.images import format as fmt
from campata.images import vendors
from campata.images.capture_time import XMP_DATE_PROPERTIES, capture_time, gps_datetime
from campata.images.orientation import (
    OrientationError,
    hpr_from_matrix,
    hpr_from_quaternion,
    matrix_from_hpr,
    matrix_from_quaternion,
    normalize_quaternion,
    optical_axis_enu,
    quaternion_angle_deg,
    quaternion_from_hpr,
    quaternion_from_matrix,
)
from campata.images.pose import UNKNOWN_TILT_UNCERTAINTY_DEG, CameraOffset, CameraPose, ImageMetadata, Intrinsics
from campata.images.xmp import (
    DJI_NS,
    EXIF_XMP_NS,
    GPANO_NS,
    PIX4D_CAMERA_NS,
    SENSEFLY_CAMERA_NS,
    SKYDIO_NS,
    XmpError,
    XmpProperties,
    parse_xmp,
    xmp_to_json,
)

GPS_IFD = 0x8825
EXIF_IFD = 0x8769
MAKERNOTE_TAG = 0x927C

# Stated 1-sigma uncertainties for third-party photos that do not state their own.
PHONE_POSITION_UNCERTAINTY_M = 15.0
"""Phone GNSS without GPSHPositioningError or DOP (urban conditions)."""
UERE_M = 5.0
"""User-equivalent range error multiplying GPSDOP for a horizontal uncertainty estimate."""
PHONE_HEADING_TRUE_UNCERTAINTY_DEG = 10.0
"""Phone compass heading (already referred to true north by the phone)."""
PHONE_HEADING_MAGNETIC_UNCERTAINTY_DEG = 12.0
"""Phone magnetic heading corrected with the WMM declination (compass error plus local anomalies)."""
DRONE_GNSS_POSITION_UNCERTAINTY_M = 5.0
DRONE_RTK_POSITION_UNCERTAINTY_M = 0.05
DRONE_HEADING_UNCERTAINTY_DEG = vendors.DRONE_HEADING_UNCERTAINTY_DEG
HEADING_DISAGREEMENT_DEG = 10.0
"""A compass heading (GPSImgDirection) further than this from the chosen orientation's heading is
reported (phone compasses are good to about 10 degrees)."""
GPANO_HEADING_UNCERTAINTY_DEG = 5.0
DEFAULT_HFOV_DEG = 60.0
"""Assumed horizontal field of view when the file gives no focal length (a typical phone camera)."""
FULL_FRAME_WIDTH_MM = 36.0

ALTITUDE_RANGE_M = (-1000.0, 20000.0)

EXIF_TIME_TAGS = {
    "DateTimeOriginal": ExifTags.Base.DateTimeOriginal,
    "OffsetTimeOriginal": ExifTags.Base.OffsetTimeOriginal,
    "SubSecTimeOriginal": ExifTags.Base.SubsecTimeOriginal,
    "DateTimeDigitized": ExifTags.Base.DateTimeDigitized,
    "OffsetTimeDigitized": ExifTags.Base.OffsetTimeDigitized,
    "SubSecTimeDigitized": ExifTags.Base.SubsecTimeDigitized,
}
"""The Exif IFD's capture-time tags (Exif 2.32 table 9) as :func:`capture_time` names them."""


class PoseInvalidError(ValueError):
    """The metadata states a pose that cannot be right (latitude 91, zero denominator, NaN...)."""


def _ascii(value) -> str | None:
    if value is None:
        return None
    if isinstance(value, bytes):
        value = value.decode("ascii", "replace")
    text = str(value).replace("\x00", "").strip()
    return text or None


def _rational(value, tag: str) -> float:
    """One EXIF RATIONAL as a float; a zero denominator or a non-finite value is invalid."""
    if isinstance(value, TiffImagePlugin.IFDRational):
        if value.denominator == 0:
            raise PoseInvalidError(f"{tag} has a zero denominator")
        out = float(value.numerator) / float(value.denominator)
    elif isinstance(value, (int, float)):
        out = float(value)
    else:
        raise PoseInvalidError(f"{tag} is not a number")
    if not math.isfinite(out):
        raise PoseInvalidError(f"{tag} is not a finite number")
    return out


def _dms(value, tag: str) -> float:
    """GPSLatitude/GPSLongitude: three RATIONALs degrees, minutes, seconds (EXIF 2.32, 4.6.6)."""
    if not isinstance(value, (tuple, list)) or len(value) == 0:
        raise PoseInvalidError(f"{tag} must be three rationals")
    parts = [_rational(v, tag) for v in value] + [0.0, 0.0]
    d, m, s = parts[0], parts[1], parts[2]
    if d < 0 or m < 0 or s < 0:
        raise PoseInvalidError(f"{tag} has a negative component")
    return d + m / 60.0 + s / 3600.0


def _json_value(value):
    if isinstance(value, TiffImagePlugin.IFDRational):
        return None if value.denominator == 0 else float(value.numerator) / float(value.denominator)
    if isinstance(value, bytes):
        text = value.rstrip(b"\x00")
        if all(32 <= c < 127 for c in text):
            return text.decode("ascii")
        return {"base64": base64.b64encode(value).decode("ascii")}
    if isinstance(value, str):
        return value.replace("\x00", "").strip()
    if isinstance(value, (tuple, list)):
        return [_json_value(v) for v in value]
    if isinstance(value, float) and not math.isfinite(value):
        return None
    if isinstance(value, (int, float)):
        return value
    return str(value)


_BASE_NAMES = {t.value: t.name for t in ExifTags.Base}
_GPS_NAMES = {t.value: t.name for t in ExifTags.GPS}

MAX_JSON_BINARY_BYTES = 4096
"""Binary tags larger than this (maker notes, thumbnails) are summarised, not copied, in the JSON."""


def _ifd_json(ifd, names: dict[int, str]) -> dict:
    out: dict = {}
    for tag, value in ifd.items():
        name = names.get(tag, f"0x{tag:04x}")
        if isinstance(value, bytes) and len(value) > MAX_JSON_BINARY_BYTES:
            out[name] = {"omitted_bytes": len(value)}
        elif isinstance(value, dict):
            continue
        else:
            out[name] = _json_value(value)
    return out


def _gps_fix_time(gps: dict) -> tuple[datetime | None, str | None]:
    """The UTC time of the GPS fix (GPSDateStamp + GPSTimeStamp), and the problem of a malformed one."""
    date = _ascii(gps.get(ExifTags.GPS.GPSDateStamp))
    stamp = gps.get(ExifTags.GPS.GPSTimeStamp)
    if date is None and stamp is None:
        return None, None
    if date is None or not isinstance(stamp, (tuple, list)) or len(stamp) != 3:
        return None, None
    try:
        h, m, s = (_rational(v, "GPSTimeStamp") for v in stamp)
    except PoseInvalidError as exc:
        return None, f"{exc}: GPS time ignored"
    return gps_datetime(date, (h, m, s))


def _float(props: XmpProperties, ns: str, name: str) -> float | None:
    try:
        return vendors.xmp_number(props, ns, name)
    except vendors.VendorBlockError as exc:
        raise PoseInvalidError(str(exc)) from exc


def _check_position(lat: float, lon: float, alt: float | None) -> None:
    if not -90.0 <= lat <= 90.0:
        raise PoseInvalidError(f"latitude {lat:g} is outside [-90, 90] degrees")
    if not -180.0 <= lon <= 180.0:
        raise PoseInvalidError(f"longitude {lon:g} is outside [-180, 180] degrees")
    if alt is not None and not ALTITUDE_RANGE_M[0] <= alt <= ALTITUDE_RANGE_M[1]:
        raise PoseInvalidError(f"altitude {alt:g} m is outside {ALTITUDE_RANGE_M} m")


class _Gps:
    """The GPS IFD, decoded lazily so that each source reads only the tags it needs.
    ``ellipsoidal`` names the camera whose GPSAltitude is a height above the WGS-84 ellipsoid
    (:func:`vendors.ellipsoidal_gps_altitude`): it is turned into one above sea level (EGM96)."""

    def __init__(self, ifd: dict, ellipsoidal: str | None = None):
        self.ifd = ifd
        self.ellipsoidal = ellipsoidal

    def has_position(self) -> bool:
        return ExifTags.GPS.GPSLatitude in self.ifd and ExifTags.GPS.GPSLongitude in self.ifd

    def position(self) -> tuple[float, float]:
        lat = _dms(self.ifd[ExifTags.GPS.GPSLatitude], "GPSLatitude")
        lon = _dms(self.ifd[ExifTags.GPS.GPSLongitude], "GPSLongitude")
        lat_ref = (_ascii(self.ifd.get(ExifTags.GPS.GPSLatitudeRef)) or "N").upper()
        lon_ref = (_ascii(self.ifd.get(ExifTags.GPS.GPSLongitudeRef)) or "E").upper()
        if lat_ref not in ("N", "S") or lon_ref not in ("E", "W"):
            raise PoseInvalidError(f"GPS refs {lat_ref!r}/{lon_ref!r} are not N/S and E/W")
        lat = -lat if lat_ref == "S" else lat
        lon = -lon if lon_ref == "W" else lon
        _check_position(lat, lon, None)
        return lat, lon

    def _written_altitude_m(self) -> float | None:
        raw = self.ifd.get(ExifTags.GPS.GPSAltitude)
        if raw is None:
            return None
        alt = _rational(raw, "GPSAltitude")
        ref = self.ifd.get(ExifTags.GPS.GPSAltitudeRef)
        ref_value = ref[0] if isinstance(ref, bytes) and ref else ref
        # GPSAltitudeRef 0: above sea level; 1: below sea level (EXIF 2.32, 4.6.6).
        return -alt if ref_value == 1 else alt

    def _undulation_m(self) -> float:
        """EGM96 geoid height at the photo's position (raises GeoidUnavailableError, PoseInvalidError)."""
        from campata.geo.geoid import geoid_undulation_m

        lat, lon = self.position()
        return geoid_undulation_m(lat, lon)

    def altitude_m(self) -> float | None:
        """Metres above sea level: GPSAltitude as written, or for an ellipsoidal one minus the
        geoid height (None when there is no position or no geoid model to convert it with)."""
        from campata.geo.geoid import GeoidUnavailableError

        alt = self._written_altitude_m()
        if alt is None or self.ellipsoidal is None:
            return alt
        if not self.has_position():
            return None
        try:
            return alt - self._undulation_m()
        except GeoidUnavailableError:
            return None

    def altitude_note(self) -> str | None:
        """What was done to an ellipsoidal GPSAltitude, for the pose's notes (None otherwise)."""
        from campata.geo.geoid import GeoidUnavailableError

        alt = self._written_altitude_m()
        if alt is None or self.ellipsoidal is None or not self.has_position():
            return None
        try:
            n = self._undulation_m()
        except GeoidUnavailableError as exc:
            return f"GPSAltitude {alt:.2f} m is above the WGS-84 ellipsoid ({self.ellipsoidal}) and {exc}: no altitude"
        return (f"GPSAltitude {alt:.2f} m is above the WGS-84 ellipsoid ({self.ellipsoidal}): {alt - n:.2f} m above"
                f" sea level with the EGM96 geoid {n:.2f} m above the ellipsoid there")

    def img_direction(self) -> tuple[float, str] | None:
        raw = self.ifd.get(ExifTags.GPS.GPSImgDirection)
        if raw is None:
            return None
        heading = _rational(raw, "GPSImgDirection")
        if not 0.0 <= heading <= 360.0:
            raise PoseInvalidError(f"GPSImgDirection {heading:g} is outside [0, 360] degrees")
        ref = (_ascii(self.ifd.get(ExifTags.GPS.GPSImgDirectionRef)) or "M").upper()
        # An absent ref is read as magnetic: EXIF leaves it undefined and phones default to magnetic.
        return heading % 360.0, "T" if ref == "T" else "M"

    def h_positioning_error_m(self) -> float | None:
        raw = self.ifd.get(ExifTags.GPS.GPSHPositioningError)
        if raw is None:
            return None
        value = _rational(raw, "GPSHPositioningError")
        return value if value > 0 else None

    def dop(self) -> float | None:
        raw = self.ifd.get(ExifTags.GPS.GPSDOP)
        if raw is None:
            return None
        try:
            value = _rational(raw, "GPSDOP")
        except PoseInvalidError:
            return None
        return value if value > 0 else None


def magnetic_declination_deg(lat_deg: float, lon_deg: float, alt_m: float, when: datetime | None) -> float:
    """Declination (east positive, degrees) from the World Magnetic Model of the capture epoch."""
    from pygeomag import GeoMag

    when = when or datetime.now(UTC)
    year = when.year + (when.timetuple().tm_yday - 1) / 365.25
    if year < 2015:
        cof = "wmm/WMM_2010.COF"
    elif year < 2020:
        cof = "wmm/WMM_2015v2.COF"
    elif year < 2025:
        cof = "wmm/WMM_2020.COF"
    else:
        cof = "wmm/WMM_2025.COF"
    result = GeoMag(coefficients_file=cof).calculate(
        glat=lat_deg, glon=lon_deg, alt=alt_m / 1000.0, time=year, allow_date_outside_lifespan=True
    )
    return float(result.d)


def _xmp_intrinsics(width: int, height: int, exif_ifd: dict, props: XmpProperties) -> Intrinsics | None:
    """A vendor's calibrated camera in XMP, for the image as stored:

    - DJI ``drone-dji:CalibratedFocalLength`` and ``CalibratedOpticalCenterX/Y`` (pixels);
    - Skydio ``drone-skydio:CalibratedFocalLength`` {X, Y} and ``CalibratedOpticalCenter`` {X, Y}
      (pixels);
    - Pix4D ``Camera:PerspectiveFocalLength`` in ``PerspectiveFocalLengthUnits`` "mm" (with the Exif
      focal-plane resolution for the pixel pitch) or "px", principal point ``Camera:PrincipalPoint``
      "x,y" in mm from the top-left corner (Parrot's photo metadata table).
    """
    try:
        f = vendors.xmp_number(props, DJI_NS, "CalibratedFocalLength")
        cx = vendors.xmp_number(props, DJI_NS, "CalibratedOpticalCenterX")
        cy = vendors.xmp_number(props, DJI_NS, "CalibratedOpticalCenterY")
        if f and f > 0:
            return Intrinsics(width, height, f, f, cx if cx is not None else width / 2.0,
                              cy if cy is not None else height / 2.0, "drone-dji-calibrated")
        fx = vendors.xmp_number(props, SKYDIO_NS, "CalibratedFocalLength/X")
        fy = vendors.xmp_number(props, SKYDIO_NS, "CalibratedFocalLength/Y")
        cx = vendors.xmp_number(props, SKYDIO_NS, "CalibratedOpticalCenter/X")
        cy = vendors.xmp_number(props, SKYDIO_NS, "CalibratedOpticalCenter/Y")
        if fx and fx > 0:
            return Intrinsics(width, height, fx, fy if fy and fy > 0 else fx, cx if cx is not None else width / 2.0,
                              cy if cy is not None else height / 2.0, "drone-skydio-calibrated")
        for ns in (PIX4D_CAMERA_NS, SENSEFLY_CAMERA_NS):
            focal = vendors.xmp_number(props, ns, "PerspectiveFocalLength")
            if not focal or focal <= 0:
                continue
            units = str(props.get((ns, "PerspectiveFocalLengthUnits")) or "mm").strip().lower()
            px_per_mm = _focal_plane_px_per_mm(exif_ifd)
            if units == "px":
                px_per_mm, f_px = px_per_mm or 0.0, focal
            elif units == "mm" and px_per_mm:
                f_px = focal * px_per_mm
            else:
                continue
            cx, cy = width / 2.0, height / 2.0
            pp = props.get((ns, "PrincipalPoint"))
            if isinstance(pp, str) and px_per_mm:
                parts = pp.split(",")
                if len(parts) == 2:
                    cx, cy = float(parts[0]) * px_per_mm, float(parts[1]) * px_per_mm
            return Intrinsics(width, height, f_px, f_px, cx, cy, "pix4d-camera")
    except (vendors.VendorBlockError, ValueError):
        return None
    return None


def _focal_plane_px_per_mm(exif_ifd: dict) -> float | None:
    """Pixels per millimetre on the sensor from FocalPlaneXResolution and its unit (Exif 2.32 4.6.5)."""
    xres = exif_ifd.get(ExifTags.Base.FocalPlaneXResolution)
    unit = exif_ifd.get(ExifTags.Base.FocalPlaneResolutionUnit)
    if xres is None or unit not in (2, 3, 4, 5):
        return None
    try:
        value = _rational(xres, "FocalPlaneXResolution") / {2: 25.4, 3: 10.0, 4: 1.0, 5: 0.001}[unit]
    except PoseInvalidError:
        return None
    return value if value > 0 else None


def _stored_as_upright(stored_w: int, stored_h: int, exif_ifd: dict, props: XmpProperties,
                       orientation: int | None) -> Intrinsics | None:
    """Campata XMP intrinsics, else a vendor's calibration in XMP: both describe the image as stored
    (scaled to its size here) and are turned upright by the Exif Orientation."""
    ns = fmt.CAMPATA_XMP_NS
    try:
        w = _float(props, ns, fmt.IMAGE_WIDTH)
        h = _float(props, ns, fmt.IMAGE_HEIGHT)
        fx, fy = _float(props, ns, fmt.FX), _float(props, ns, fmt.FY)
        cx, cy = _float(props, ns, fmt.CX), _float(props, ns, fmt.CY)
        hfov, vfov = _float(props, ns, fmt.HFOV_DEG), _float(props, ns, fmt.VFOV_DEG)
    except PoseInvalidError:
        w = h = fx = fy = cx = cy = hfov = vfov = None
    stored: Intrinsics | None = None
    if w and h and w > 0 and h > 0:
        if fx and fy and fx > 0 and fy > 0 and cx is not None and cy is not None:
            stored = Intrinsics(int(w), int(h), fx, fy, cx, cy, "campata-xmp")
        elif hfov and 0 < hfov < 180:
            vf = vfov if vfov and 0 < vfov < 180 else None
            stored = Intrinsics.from_fov(int(w), int(h), hfov, vf, "campata-xmp-fov")
    if stored is None:
        stored = _xmp_intrinsics(stored_w, stored_h, exif_ifd, props)
    return None if stored is None else stored.scaled_to(stored_w, stored_h).turned_upright(orientation)


def _intrinsics(stored_w: int, stored_h: int, exif_ifd: dict, props: XmpProperties, orientation: int | None) -> Intrinsics:
    """The camera of the image as shown (as the renditions and the placement are): Campata XMP, else a
    vendor's calibration in XMP (:func:`_stored_as_upright`), else the Exif 35 mm equivalent focal
    length, else the Exif focal length with the focal-plane resolution, else :data:`DEFAULT_HFOV_DEG`."""
    upright = _stored_as_upright(stored_w, stored_h, exif_ifd, props, orientation)
    if upright is not None:
        return upright
    width, height = (stored_h, stored_w) if orientation in (5, 6, 7, 8) else (stored_w, stored_h)
    f35 = exif_ifd.get(ExifTags.Base.FocalLengthIn35mmFilm)
    if isinstance(f35, int) and f35 > 0:
        # 35 mm equivalent focal length across the long side of a 36 x 24 mm frame.
        hfov_long = math.degrees(2.0 * math.atan(FULL_FRAME_WIDTH_MM / (2.0 * f35)))
        if width >= height:
            return Intrinsics.from_fov(width, height, hfov_long, None, "exif-focal-35mm")
        f = max(width, height) / (2.0 * math.tan(math.radians(hfov_long) / 2.0))
        return Intrinsics(width, height, f, f, width / 2.0, height / 2.0, "exif-focal-35mm")
    focal = exif_ifd.get(ExifTags.Base.FocalLength)
    px_per_mm = _focal_plane_px_per_mm(exif_ifd)
    try:
        if focal is not None and px_per_mm is not None:
            f_px = _rational(focal, "FocalLength") * px_per_mm
            if f_px > 0:
                return Intrinsics(width, height, f_px, f_px, width / 2.0, height / 2.0, "exif-focal-plane")
    except PoseInvalidError:
        pass
    return Intrinsics.from_fov(width, height, DEFAULT_HFOV_DEG, None, "default")


def _campata_pose(props: XmpProperties, gps: _Gps) -> CameraPose | None:
    ns = fmt.CAMPATA_XMP_NS
    lat, lon = _float(props, ns, fmt.LATITUDE), _float(props, ns, fmt.LONGITUDE)
    if lat is None or lon is None:
        return None
    alt = _float(props, ns, fmt.ALTITUDE_MSL)
    _check_position(lat, lon, alt)
    q_parts = [_float(props, ns, name) for name in fmt.QUATERNION]
    if any(v is None for v in q_parts):
        raise PoseInvalidError("Campata XMP has a position but no complete camera-to-ENU quaternion")
    try:
        q = normalize_quaternion(dict(zip(("x", "y", "z", "w"), q_parts, strict=True)))
    except OrientationError as exc:
        raise PoseInvalidError(str(exc)) from exc
    heading, pitch, roll = hpr_from_quaternion(q)
    pos_unc = _float(props, ns, fmt.POSITION_UNCERTAINTY_M)
    head_unc = _float(props, ns, fmt.HEADING_UNCERTAINTY_DEG)
    if pos_unc is None or pos_unc < 0 or head_unc is None or head_unc < 0:
        raise PoseInvalidError("Campata XMP must state non-negative position and heading uncertainties")
    mode = props.get((ns, fmt.REGISTRATION_MODE))
    if not isinstance(mode, str) or not mode:
        raise PoseInvalidError("Campata XMP must state its registration mode")
    return CameraPose(
        camera_offset=_camera_offset(props),
        latitude_deg=lat,
        longitude_deg=lon,
        altitude_m=alt,
        altitude_ellipsoid_m=_float(props, ns, fmt.ALTITUDE_ELLIPSOID),
        source="campata-xmp",
        registration_mode=mode,
        position_uncertainty_m=pos_unc,
        vertical_uncertainty_m=_float(props, ns, fmt.VERTICAL_UNCERTAINTY_M),
        heading_uncertainty_deg=head_unc,
        tilt_uncertainty_deg=_float(props, ns, fmt.TILT_UNCERTAINTY_DEG),
        orientation="full",
        q_cameraToEnu=q,
        heading_deg=heading,
        pitch_deg=pitch,
        roll_deg=roll,
        heading_reference="true",
    )


def _camera_offset(props: XmpProperties) -> CameraOffset | None:
    """The camera offset group of a Campata pose (all of it or none), else None."""
    ns = fmt.CAMPATA_XMP_NS
    names = (*fmt.CAMERA_IN_VIEWER, *fmt.CAMERA_TO_VIEWER_Q, fmt.CAMERA_OFFSET_SOURCE, fmt.CAMERA_OFFSET_UNCERTAINTY_M)
    present = [name for name in names if (ns, name) in props]
    if not present:
        return None
    if len(present) != len(names):
        missing = ", ".join(name for name in names if name not in present)
        raise PoseInvalidError(f"Campata XMP states a camera offset without {missing}")
    t = tuple(_float(props, ns, name) for name in fmt.CAMERA_IN_VIEWER)
    q_parts = [_float(props, ns, name) for name in fmt.CAMERA_TO_VIEWER_Q]
    uncertainty = _float(props, ns, fmt.CAMERA_OFFSET_UNCERTAINTY_M)
    source = props.get((ns, fmt.CAMERA_OFFSET_SOURCE))
    if source not in fmt.CAMERA_OFFSET_SOURCES:
        raise PoseInvalidError(f"Campata XMP camera offset source {source!r} is none of {', '.join(fmt.CAMERA_OFFSET_SOURCES)}")
    if uncertainty is None or uncertainty < 0:
        raise PoseInvalidError("Campata XMP must state a non-negative camera offset uncertainty")
    try:
        q = normalize_quaternion(dict(zip(("x", "y", "z", "w"), q_parts, strict=True)))
    except OrientationError as exc:
        raise PoseInvalidError(f"Campata XMP camera-to-viewer rotation: {exc}") from exc
    return CameraOffset(t_cameraInViewer_m=t, q_cameraToViewer=q, source=source, uncertainty_m=uncertainty)


def _gps_position_uncertainty(gps: _Gps, default_m: float) -> float:
    err = gps.h_positioning_error_m()
    if err is not None:
        return err
    dop = gps.dop()
    return dop * UERE_M if dop is not None else default_m


def _usable_altitude(alt: float | None, vertical_uncertainty_m: float | None) -> tuple[float | None, str | None]:
    """A GPSAltitude of exactly 0 with no vertical accuracy is no altitude (module docstring)."""
    if alt == 0.0 and vertical_uncertainty_m is None:
        return None, "GPSAltitude 0 without a vertical accuracy: read as no altitude"
    return alt, None


_GPS_COORDINATE = re.compile(r"^(\d{1,3}),(\d{1,2}(?:\.\d+)?)(?:,(\d{1,2}(?:\.\d+)?))?([NSEW])$")


def xmp_gps_coordinate(text: object) -> float | None:
    """An XMP exif:GPSLatitude/GPSLongitude, "DDD,MM,SSk" or "DDD,MM.mmk" (XMP Specification Part 2,
    GPSCoordinate), as signed degrees; None for anything else.

    >>> xmp_gps_coordinate("48,21.1367729995753N"), xmp_gps_coordinate("2,49,9.3W")
    (48.35227954999292, -2.81925)
    """
    m = _GPS_COORDINATE.match(text.strip()) if isinstance(text, str) else None
    if m is None:
        return None
    value = int(m.group(1)) + float(m.group(2)) / 60.0 + float(m.group(3) or 0.0) / 3600.0
    return -value if m.group(4) in "SW" else value


def _xmp_position(props: XmpProperties) -> tuple[float, float] | None:
    """The position a drone's XMP states when the Exif GPS IFD is missing: DJI GpsLatitude /
    GpsLongitude (older firmware: GpsLongtitude), Skydio Latitude / Longitude, the XMP exif schema's
    GPSLatitude / GPSLongitude (Parrot writes them beside its Exif GPS IFD)."""
    for ns, lat_name, lon_names in ((DJI_NS, "GpsLatitude", ("GpsLongitude", "GpsLongtitude")),
                                    (SKYDIO_NS, "Latitude", ("Longitude",))):
        lat = _float(props, ns, lat_name)
        lon = next((v for v in (_float(props, ns, n) for n in lon_names) if v is not None), None)
        if lat is not None and lon is not None:
            _check_position(lat, lon, None)
            return lat, lon
    lat = xmp_gps_coordinate(props.get((EXIF_XMP_NS, "GPSLatitude")))
    lon = xmp_gps_coordinate(props.get((EXIF_XMP_NS, "GPSLongitude")))
    if lat is not None and lon is not None:
        _check_position(lat, lon, None)
        return lat, lon
    return None


@dataclass(frozen=True)
class _Attitude:
    """One orientation candidate: its source and its camera-to-ENU rotation (or heading only)."""

    source: str
    r_cameraToEnu: np.ndarray | None
    heading_deg: float


def _heading_of(r: np.ndarray) -> float:
    return hpr_from_matrix(r)[0]


def _disagreements(chosen: _Attitude, others: list[_Attitude]) -> list[str]:
    """Notes for the candidates that disagree with the chosen one (module docstring)."""
    notes = []
    for other in others:
        if other.r_cameraToEnu is not None and chosen.r_cameraToEnu is not None:
            angle = quaternion_angle_deg(quaternion_from_matrix(chosen.r_cameraToEnu),
                                         quaternion_from_matrix(other.r_cameraToEnu))
            if angle > vendors.DISAGREEMENT_DEG:
                notes.append(f"{other.source} disagrees with {chosen.source} by {angle:.1f} deg; "
                             f"{chosen.source} used (reader precedence)")
            continue
        # A heading-only source: compare the azimuth of the optical axis, unless it is near vertical.
        if chosen.r_cameraToEnu is not None:
            axis = optical_axis_enu(chosen.r_cameraToEnu)
            if math.hypot(axis[0], axis[1]) < 0.2:
                continue
        diff = abs((other.heading_deg - chosen.heading_deg + 180.0) % 360.0 - 180.0)
        if diff > HEADING_DISAGREEMENT_DEG:
            notes.append(f"{other.source} heading disagrees with {chosen.source} by {diff:.1f} deg; "
                         f"{chosen.source} used (reader precedence)")
    return notes


def _pose_from_attitude(
    lat: float, lon: float, alt: float | None, r: np.ndarray, hpr: tuple[float, float, float] | None, **fields
) -> CameraPose:
    _check_position(lat, lon, alt)
    q = quaternion_from_matrix(r)
    heading, pitch, roll = hpr if hpr is not None else hpr_from_matrix(r)
    return CameraPose(latitude_deg=lat, longitude_deg=lon, altitude_m=alt, q_cameraToEnu=q,
                      heading_deg=heading, pitch_deg=pitch, roll_deg=roll, **fields)


def _with_vendor_disagreements(
    pose: CameraPose, props: XmpProperties, makernote: tuple[str | None, bytes | None, bool], problems: list[str]
) -> CameraPose:
    """A Campata pose with notes for the vendor blocks of the same photo that disagree with it (a
    drone photo posed by Campata keeps its gimbal block; the Campata pose has precedence)."""
    blocks, block_problems = vendors.vendor_attitudes(props, makernote)
    problems.extend(block_problems)
    assert pose.q_cameraToEnu is not None and pose.heading_deg is not None
    ours = _Attitude("campata-xmp", matrix_from_quaternion(pose.q_cameraToEnu), pose.heading_deg)
    notes = _disagreements(ours, [_Attitude(b.source, b.r_cameraToEnu, _heading_of(b.r_cameraToEnu)) for b in blocks])
    return replace(pose, notes=pose.notes + tuple(notes)) if notes else pose


def _third_party_pose(
    props: XmpProperties, makernote: tuple[str | None, bytes | None, bool], gps: _Gps, when: datetime | None,
    problems: list[str],
) -> CameraPose | None:
    """The pose of a photo without Campata XMP: a vendor block, else GPano, else the phone's EXIF."""
    blocks, block_problems = vendors.vendor_attitudes(props, makernote)
    problems.extend(block_problems)
    if gps.has_position():
        lat, lon = gps.position()
    else:
        xmp_position = _xmp_position(props) if blocks else None
        if xmp_position is None:
            return None
        lat, lon = xmp_position
    notes: list[str] = []
    candidates: list[_Attitude] = [_Attitude(b.source, b.r_cameraToEnu, _heading_of(b.r_cameraToEnu)) for b in blocks]
    gpano_heading = _float(props, GPANO_NS, "PoseHeadingDegrees")
    if gpano_heading is not None:
        pitch = _float(props, GPANO_NS, "PosePitchDegrees") or 0.0
        roll = _float(props, GPANO_NS, "PoseRollDegrees") or 0.0
        if not -90.0 <= pitch <= 90.0:
            raise PoseInvalidError(f"pitch {pitch:g} is outside [-90, 90] degrees")
        candidates.append(_Attitude("gpano", matrix_from_hpr(gpano_heading % 360.0, pitch, roll), gpano_heading % 360.0))
    direction = gps.img_direction()
    declination = None
    if direction is not None:
        heading, ref = direction
        if ref == "M":
            declination = magnetic_declination_deg(lat, lon, gps.altitude_m() or 0.0, when)
            heading = (heading + declination) % 360.0
        candidates.append(_Attitude("exif-gps", None, heading))

    if blocks:
        block = blocks[0]
        chosen = candidates[0]
        notes += _disagreements(chosen, candidates[1:])
        vertical = block.vertical_uncertainty_m
        alt, alt_note = _usable_altitude(
            block.altitude_msl_m if block.altitude_msl_m is not None else gps.altitude_m(), vertical)
        notes += [n for n in (gps.altitude_note() if block.altitude_msl_m is None else None, alt_note) if n]
        if block.relative_altitude_m is not None:
            notes.append(f"{block.relative_altitude_m:g} m above the take-off point (not an altitude above sea level)")
        pos_unc = block.position_uncertainty_m
        if pos_unc is None:
            pos_unc = DRONE_RTK_POSITION_UNCERTAINTY_M if block.rtk_fixed else _gps_position_uncertainty(
                gps, DRONE_GNSS_POSITION_UNCERTAINTY_M)
        return _pose_from_attitude(
            lat, lon, alt, block.r_cameraToEnu, block.hpr_deg,
            source=block.source, registration_mode="drone-rtk" if block.rtk_fixed else "drone-gnss",
            position_uncertainty_m=pos_unc, vertical_uncertainty_m=vertical, orientation="full",
            heading_uncertainty_deg=DRONE_HEADING_UNCERTAINTY_DEG, heading_reference="true",
            relative_altitude_m=block.relative_altitude_m, notes=tuple(notes + list(block.notes)),
        )

    alt, alt_note = _usable_altitude(gps.altitude_m(), None)
    notes += [n for n in (gps.altitude_note(), alt_note) if n]
    pos_unc = _gps_position_uncertainty(gps, PHONE_POSITION_UNCERTAINTY_M)
    if gpano_heading is not None:
        chosen = candidates[0]
        notes += _disagreements(chosen, candidates[1:])
        return _pose_from_attitude(
            lat, lon, alt, chosen.r_cameraToEnu,
            (gpano_heading % 360.0, _float(props, GPANO_NS, "PosePitchDegrees") or 0.0,
             _float(props, GPANO_NS, "PoseRollDegrees") or 0.0),
            source="gpano", registration_mode="camera-gnss", position_uncertainty_m=pos_unc, orientation="full",
            heading_uncertainty_deg=GPANO_HEADING_UNCERTAINTY_DEG, heading_reference="true", notes=tuple(notes),
        )
    _check_position(lat, lon, alt)
    if direction is None:
        return CameraPose(
            latitude_deg=lat, longitude_deg=lon, altitude_m=alt, source="exif-gps", registration_mode="camera-gnss",
            position_uncertainty_m=pos_unc, orientation="none",
            notes=tuple(["no GPSImgDirection: position only", *notes]),
        )
    heading = candidates[-1].heading_deg
    ref = direction[1]
    notes.insert(0, "pitch and roll not recorded: assumed level")
    if declination is not None:
        notes.append(f"magnetic heading corrected by WMM declination {declination:+.2f} deg")
    q = quaternion_from_hpr(heading, 0.0, 0.0)
    return CameraPose(
        latitude_deg=lat, longitude_deg=lon, altitude_m=alt, source="exif-gps", registration_mode="phone-gnss",
        position_uncertainty_m=pos_unc, orientation="heading", q_cameraToEnu=q, heading_deg=heading,
        pitch_deg=0.0, roll_deg=0.0,
        heading_uncertainty_deg=PHONE_HEADING_TRUE_UNCERTAINTY_DEG if ref == "T" else PHONE_HEADING_MAGNETIC_UNCERTAINTY_DEG,
        tilt_uncertainty_deg=UNKNOWN_TILT_UNCERTAINTY_DEG,
        heading_reference="true" if ref == "T" else "magnetic-corrected",
        magnetic_declination_deg=declination, notes=tuple(notes),
    )


UPRIGHT_TURN_DEG = {3: 180.0, 6: 90.0, 8: -90.0}
"""Exif Orientation -> the turn about the optical axis from the stored image's camera frame to the
shown image's: the shown image's right edge is the stored top edge for 6 (x_shown = y_stored), the
stored bottom edge for 8, the stored left edge for 3 (TIFF 6.0 Orientation)."""


def _pose_turned_upright(pose: CameraPose, orientation: int | None) -> CameraPose:
    """A Campata pose (its camera frame is the image as stored) for the image as shown."""
    if orientation in (2, 4, 5, 7):
        return replace(pose, notes=pose.notes + (
            f"mirrored Exif Orientation {orientation}: the pose is of the image as stored",))
    turn = UPRIGHT_TURN_DEG.get(orientation or 1)
    if turn is None or pose.q_cameraToEnu is None:
        return pose
    r = matrix_from_quaternion(pose.q_cameraToEnu) @ _rz_deg(turn)
    heading, pitch, roll = hpr_from_matrix(r)
    offset = pose.camera_offset
    if offset is not None:  # the same camera frame, turned: the viewer's pose stays what it was
        offset = replace(offset, q_cameraToViewer=quaternion_from_matrix(matrix_from_quaternion(offset.q_cameraToViewer) @ _rz_deg(turn)))
    return replace(pose, q_cameraToEnu=quaternion_from_matrix(r), heading_deg=heading, pitch_deg=pitch, roll_deg=roll,
                   camera_offset=offset, notes=pose.notes + (f"turned upright with the image (Exif Orientation {orientation})",))


def _rz_deg(deg: float) -> np.ndarray:
    c, s = math.cos(math.radians(deg)), math.sin(math.radians(deg))
    return np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])


def read_metadata(image: Image.Image) -> ImageMetadata:
    """Read EXIF, XMP, capture time, intrinsics and pose of an opened (not decoded) JPEG."""
    problems: list[str] = []
    width, height = image.size
    exif_endian = "<"
    try:
        exif = image.getexif()
        exif_endian = getattr(exif, "endian", None) or "<"
        base = dict(exif)
        gps_ifd = dict(exif.get_ifd(GPS_IFD)) if GPS_IFD in exif else {}
        exif_ifd = dict(exif.get_ifd(EXIF_IFD)) if EXIF_IFD in exif else {}
    except Exception as exc:  # noqa: BLE001 - Pillow raises many types on corrupt TIFF structures
        problems.append(f"EXIF is unreadable: {exc}")
        base, gps_ifd, exif_ifd = {}, {}, {}
    if GPS_IFD in base and not gps_ifd:
        problems.append("EXIF GPS IFD pointer does not lead to a readable IFD")
    exif_json = {
        "ifd0": _ifd_json({k: v for k, v in base.items() if k not in (GPS_IFD, EXIF_IFD)}, _BASE_NAMES),
        "exif": _ifd_json(exif_ifd, _BASE_NAMES),
        "gps": _ifd_json(gps_ifd, _GPS_NAMES),
    }
    props: XmpProperties = {}
    raw_xmp = image.info.get("xmp")
    if raw_xmp:
        try:
            props = parse_xmp(raw_xmp if isinstance(raw_xmp, bytes) else str(raw_xmp).encode())
        except XmpError as exc:
            problems.append(str(exc))
    xmp_json = xmp_to_json(props, fmt.XMP_PREFIXES)

    orientation = base.get(ExifTags.Base.Orientation)
    orientation = orientation if isinstance(orientation, int) else None
    warnings: list[str] = []
    gps_fix, gps_time_problem = _gps_fix_time(gps_ifd)
    if gps_time_problem:
        warnings.append(gps_time_problem)
    when = capture_time(
        {name: _ascii(exif_ifd.get(tag)) for name, tag in EXIF_TIME_TAGS.items()},
        {k: v for k, v in ((k, xmp_json.get(k)) for k in XMP_DATE_PROPERTIES) if isinstance(v, str)},
        gps_fix,
    )
    warnings.extend(when.warnings)

    gps = _Gps(gps_ifd, vendors.ellipsoidal_gps_altitude(_ascii(base.get(ExifTags.Base.Make)),
                                                         _ascii(base.get(ExifTags.Base.Model))))
    raw_makernote = exif_ifd.get(MAKERNOTE_TAG)
    makernote = (_ascii(base.get(ExifTags.Base.Make)), raw_makernote if isinstance(raw_makernote, bytes) else None,
                 exif_endian == "<")
    pose: CameraPose | None = None
    try:
        pose = _campata_pose(props, gps)
        if pose is None:
            pose = _third_party_pose(props, makernote, gps, when.value, problems)
        else:
            pose = _with_vendor_disagreements(_pose_turned_upright(pose, orientation), props, makernote, problems)
    except PoseInvalidError as exc:
        pose = None
        problems.append(str(exc))
    if pose is not None:
        warnings.extend(problems)  # a vendor block with an impossible value, skipped
    elif not problems:
        problems.append("no position in the metadata")
    return ImageMetadata(
        width_px=width,
        height_px=height,
        exif=exif_json,
        xmp=xmp_json,
        captured_at=when.value,
        captured_at_source=when.source,
        pose=pose,
        pose_problem="; ".join(problems) if pose is None else None,
        intrinsics=_intrinsics(width, height, exif_ifd, props, orientation),
        make=_ascii(base.get(ExifTags.Base.Make)),
        model=_ascii(base.get(ExifTags.Base.Model)),
        warnings=tuple(warnings),
    )
