"""The pose reader: EXIF GPS IFD and XMP of a JPEG to a :class:`~campata.images.pose.CameraPose`.

Sources, best first (the format is specified in ``docs``/DESIGN.md "Pose in image metadata" and in
:mod:`campata.images.format`):

1. the Campata XMP namespace (full camera-to-ENU quaternion, full-precision position, intrinsics,
   registration mode and uncertainty), written by Campata's AR page;
2. GPano PoseHeadingDegrees/PosePitchDegrees/PoseRollDegrees with the EXIF GPS position;
3. DJI ``drone-dji`` XMP: GimbalYaw/Pitch/RollDegree, AbsoluteAltitude, RelativeAltitude;
4. EXIF GPS (EXIF 2.32, section 4.6.6) with GPSImgDirection (a phone): heading only, true or
   magnetic (magnetic headings are corrected with the World Magnetic Model), larger uncertainty;
5. EXIF GPS position alone: orientation ``none``.

A photo without a usable position yields ``pose=None`` and a ``pose_problem`` saying why: such photos
are kept (the scene's inbox), never dropped. Corrupt metadata never raises out of :func:`read_metadata`.
"""

from __future__ import annotations

import base64
import math
from datetime import UTC, datetime, timedelta

from PIL import ExifTags, Image, TiffImagePlugin

from campata.images import format as fmt
from campata.images.orientation import (
    OrientationError,
    hpr_from_quaternion,
    normalize_quaternion,
    quaternion_from_hpr,
)
from campata.images.pose import UNKNOWN_TILT_UNCERTAINTY_DEG, CameraPose, ImageMetadata, Intrinsics
from campata.images.xmp import DJI_NS, GPANO_NS, XmpError, XmpProperties, parse_xmp, xmp_to_json

GPS_IFD = 0x8825
EXIF_IFD = 0x8769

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
DRONE_HEADING_UNCERTAINTY_DEG = 3.0
GPANO_HEADING_UNCERTAINTY_DEG = 5.0
DEFAULT_HFOV_DEG = 60.0
"""Assumed horizontal field of view when the file gives no focal length (a typical phone camera)."""
FULL_FRAME_WIDTH_MM = 36.0

ALTITUDE_RANGE_M = (-1000.0, 20000.0)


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


def _parse_exif_datetime(text: str | None, offset: str | None, subsec: str | None) -> datetime | None:
    if not text:
        return None
    try:
        dt = datetime.strptime(text.strip()[:19], "%Y:%m:%d %H:%M:%S")
    except ValueError:
        return None
    if subsec and subsec.strip().isdigit():
        dt = dt.replace(microsecond=int((subsec.strip() + "000000")[:6]))
    if offset:
        try:
            sign = -1 if offset.strip().startswith("-") else 1
            hh, mm = offset.strip().lstrip("+-").split(":")
            tz = timedelta(hours=int(hh), minutes=int(mm)) * sign
            return (dt - tz).replace(tzinfo=UTC)
        except ValueError:
            pass
    return dt


def _gps_datetime(gps: dict) -> datetime | None:
    date = _ascii(gps.get(ExifTags.GPS.GPSDateStamp))
    stamp = gps.get(ExifTags.GPS.GPSTimeStamp)
    if not date or not isinstance(stamp, (tuple, list)) or len(stamp) != 3:
        return None
    try:
        h, m, s = (_rational(v, "GPSTimeStamp") for v in stamp)
        day = datetime.strptime(date[:10], "%Y:%m:%d").replace(tzinfo=UTC)
    except (PoseInvalidError, ValueError):
        return None
    if not (0 <= h < 24 and 0 <= m < 60 and 0 <= s < 61):
        return None
    return day + timedelta(hours=h, minutes=m, seconds=s)


def _float(props: XmpProperties, ns: str, name: str) -> float | None:
    raw = props.get((ns, name))
    if raw is None or isinstance(raw, list) or raw == "":
        return None
    try:
        value = float(raw)
    except ValueError as exc:
        raise PoseInvalidError(f"XMP {name}={raw!r} is not a number") from exc
    if not math.isfinite(value):
        raise PoseInvalidError(f"XMP {name} is not a finite number")
    return value


def _check_position(lat: float, lon: float, alt: float | None) -> None:
    if not -90.0 <= lat <= 90.0:
        raise PoseInvalidError(f"latitude {lat:g} is outside [-90, 90] degrees")
    if not -180.0 <= lon <= 180.0:
        raise PoseInvalidError(f"longitude {lon:g} is outside [-180, 180] degrees")
    if alt is not None and not ALTITUDE_RANGE_M[0] <= alt <= ALTITUDE_RANGE_M[1]:
        raise PoseInvalidError(f"altitude {alt:g} m is outside {ALTITUDE_RANGE_M} m")


class _Gps:
    """The GPS IFD, decoded lazily so that each source reads only the tags it needs."""

    def __init__(self, ifd: dict):
        self.ifd = ifd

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

    def altitude_m(self) -> float | None:
        raw = self.ifd.get(ExifTags.GPS.GPSAltitude)
        if raw is None:
            return None
        alt = _rational(raw, "GPSAltitude")
        ref = self.ifd.get(ExifTags.GPS.GPSAltitudeRef)
        ref_value = ref[0] if isinstance(ref, bytes) and ref else ref
        # GPSAltitudeRef 0: above sea level; 1: below sea level (EXIF 2.32, 4.6.6).
        return -alt if ref_value == 1 else alt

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


def _intrinsics(width: int, height: int, exif_ifd: dict, props: XmpProperties) -> Intrinsics:
    ns = fmt.CAMPATA_XMP_NS
    try:
        w = _float(props, ns, fmt.IMAGE_WIDTH)
        h = _float(props, ns, fmt.IMAGE_HEIGHT)
        fx, fy = _float(props, ns, fmt.FX), _float(props, ns, fmt.FY)
        cx, cy = _float(props, ns, fmt.CX), _float(props, ns, fmt.CY)
        hfov, vfov = _float(props, ns, fmt.HFOV_DEG), _float(props, ns, fmt.VFOV_DEG)
    except PoseInvalidError:
        w = h = fx = fy = cx = cy = hfov = vfov = None
    if w and h and w > 0 and h > 0:
        if fx and fy and fx > 0 and fy > 0 and cx is not None and cy is not None:
            return Intrinsics(int(w), int(h), fx, fy, cx, cy, "campata-xmp").scaled_to(width, height)
        if hfov and 0 < hfov < 180:
            vf = vfov if vfov and 0 < vfov < 180 else None
            return Intrinsics.from_fov(int(w), int(h), hfov, vf, "campata-xmp-fov").scaled_to(width, height)
    f35 = exif_ifd.get(ExifTags.Base.FocalLengthIn35mmFilm)
    if isinstance(f35, int) and f35 > 0:
        # 35 mm equivalent focal length across the long side of a 36 x 24 mm frame.
        hfov_long = math.degrees(2.0 * math.atan(FULL_FRAME_WIDTH_MM / (2.0 * f35)))
        if width >= height:
            return Intrinsics.from_fov(width, height, hfov_long, None, "exif-focal-35mm")
        f = max(width, height) / (2.0 * math.tan(math.radians(hfov_long) / 2.0))
        return Intrinsics(width, height, f, f, width / 2.0, height / 2.0, "exif-focal-35mm")
    focal = exif_ifd.get(ExifTags.Base.FocalLength)
    xres = exif_ifd.get(ExifTags.Base.FocalPlaneXResolution)
    unit = exif_ifd.get(ExifTags.Base.FocalPlaneResolutionUnit)
    try:
        if focal is not None and xres is not None and unit in (2, 3, 4, 5):
            mm_per_unit = {2: 25.4, 3: 10.0, 4: 1.0, 5: 0.001}[unit]
            f_px = _rational(focal, "FocalLength") * _rational(xres, "FocalPlaneXResolution") / mm_per_unit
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


def _angles_pose(
    gps: _Gps,
    heading: float,
    pitch: float,
    roll: float,
    *,
    source,
    mode: str,
    pos_unc: float,
    head_unc: float,
    alt: float | None,
    **extra,
) -> CameraPose:
    lat, lon = gps.position()
    _check_position(lat, lon, alt)
    for name, v in (("heading", heading), ("pitch", pitch), ("roll", roll)):
        if not math.isfinite(v):
            raise PoseInvalidError(f"{name} is not a finite number")
    if not -90.0 <= pitch <= 90.0:
        raise PoseInvalidError(f"pitch {pitch:g} is outside [-90, 90] degrees")
    q = quaternion_from_hpr(heading % 360.0, pitch, roll)
    return CameraPose(
        latitude_deg=lat,
        longitude_deg=lon,
        altitude_m=alt,
        source=source,
        registration_mode=mode,
        position_uncertainty_m=pos_unc,
        orientation=extra.pop("orientation", "full"),
        q_cameraToEnu=q,
        heading_deg=heading % 360.0,
        pitch_deg=pitch,
        roll_deg=roll,
        heading_uncertainty_deg=head_unc,
        heading_reference=extra.pop("heading_reference", "true"),
        **extra,
    )


def _gps_position_uncertainty(gps: _Gps, default_m: float) -> float:
    err = gps.h_positioning_error_m()
    if err is not None:
        return err
    dop = gps.dop()
    return dop * UERE_M if dop is not None else default_m


def _gpano_pose(props: XmpProperties, gps: _Gps) -> CameraPose | None:
    heading = _float(props, GPANO_NS, "PoseHeadingDegrees")
    if heading is None or not gps.has_position():
        return None
    pitch = _float(props, GPANO_NS, "PosePitchDegrees") or 0.0
    roll = _float(props, GPANO_NS, "PoseRollDegrees") or 0.0
    return _angles_pose(
        gps,
        heading,
        pitch,
        roll,
        source="gpano",
        mode="camera-gnss",
        pos_unc=_gps_position_uncertainty(gps, PHONE_POSITION_UNCERTAINTY_M),
        head_unc=GPANO_HEADING_UNCERTAINTY_DEG,
        alt=gps.altitude_m(),
    )


def _dji_pose(props: XmpProperties, gps: _Gps) -> CameraPose | None:
    yaw = _float(props, DJI_NS, "GimbalYawDegree")
    if yaw is None or not gps.has_position():
        return None
    pitch = _float(props, DJI_NS, "GimbalPitchDegree") or 0.0
    roll = _float(props, DJI_NS, "GimbalRollDegree") or 0.0
    alt = _float(props, DJI_NS, "AbsoluteAltitude")
    if alt is None:
        alt = gps.altitude_m()
    rtk_flag = _float(props, DJI_NS, "RtkFlag")
    # DJI RtkFlag 50 = RTK fixed solution (DJI Enterprise XMP); anything else is a GNSS-only position.
    rtk = rtk_flag is not None and int(rtk_flag) == 50
    rtk_std = [_float(props, DJI_NS, n) for n in ("RtkStdLon", "RtkStdLat")]
    pos_unc = (
        math.hypot(*rtk_std) if rtk and all(v is not None for v in rtk_std) else
        DRONE_RTK_POSITION_UNCERTAINTY_M if rtk else DRONE_GNSS_POSITION_UNCERTAINTY_M
    )
    return _angles_pose(
        gps,
        yaw,
        pitch,
        roll,
        source="drone-dji",
        mode="drone-rtk" if rtk else "drone-gnss",
        pos_unc=pos_unc,
        head_unc=DRONE_HEADING_UNCERTAINTY_DEG,
        alt=alt,
        relative_altitude_m=_float(props, DJI_NS, "RelativeAltitude"),
    )


def _phone_pose(gps: _Gps, captured_at: datetime | None) -> CameraPose | None:
    if not gps.has_position():
        return None
    lat, lon = gps.position()
    alt = gps.altitude_m()
    _check_position(lat, lon, alt)
    pos_unc = _gps_position_uncertainty(gps, PHONE_POSITION_UNCERTAINTY_M)
    direction = gps.img_direction()
    if direction is None:
        return CameraPose(
            latitude_deg=lat,
            longitude_deg=lon,
            altitude_m=alt,
            source="exif-gps",
            registration_mode="camera-gnss",
            position_uncertainty_m=pos_unc,
            orientation="none",
            notes=("no GPSImgDirection: position only",),
        )
    heading, ref = direction
    declination = None
    notes: list[str] = ["pitch and roll not recorded: assumed level"]
    if ref == "M":
        declination = magnetic_declination_deg(lat, lon, alt or 0.0, captured_at)
        heading = (heading + declination) % 360.0
        notes.append(f"magnetic heading corrected by WMM declination {declination:+.2f} deg")
    return _angles_pose(
        gps,
        heading,
        0.0,
        0.0,
        source="exif-gps",
        mode="phone-gnss",
        pos_unc=pos_unc,
        head_unc=PHONE_HEADING_TRUE_UNCERTAINTY_DEG if ref == "T" else PHONE_HEADING_MAGNETIC_UNCERTAINTY_DEG,
        alt=alt,
        orientation="heading",
        tilt_uncertainty_deg=UNKNOWN_TILT_UNCERTAINTY_DEG,
        heading_reference="true" if ref == "T" else "magnetic-corrected",
        magnetic_declination_deg=declination,
        notes=tuple(notes),
    )


def _upright_size(width: int, height: int, ifd0: dict) -> tuple[int, int]:
    """Pixel size of the image as shown (EXIF Orientation 5-8 turn it by 90 degrees); the intrinsics,
    the placement quad and the renditions all refer to the upright image."""
    return (height, width) if ifd0.get(ExifTags.Base.Orientation) in (5, 6, 7, 8) else (width, height)


def read_metadata(image: Image.Image) -> ImageMetadata:
    """Read EXIF, XMP, capture time, intrinsics and pose of an opened (not decoded) JPEG."""
    problems: list[str] = []
    width, height = image.size
    try:
        exif = image.getexif()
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

    gps = _Gps(gps_ifd)
    captured_at = _gps_datetime(gps_ifd)
    if captured_at is None:
        campata_time = props.get((fmt.CAMPATA_XMP_NS, fmt.CAPTURE_TIME))
        if isinstance(campata_time, str):
            try:
                captured_at = datetime.fromisoformat(campata_time.replace("Z", "+00:00"))
            except ValueError:
                problems.append(f"CaptureTime {campata_time!r} is not ISO 8601")
    if captured_at is None:
        captured_at = _parse_exif_datetime(
            _ascii(exif_ifd.get(ExifTags.Base.DateTimeOriginal)) or _ascii(base.get(ExifTags.Base.DateTime)),
            _ascii(exif_ifd.get(ExifTags.Base.OffsetTimeOriginal)),
            _ascii(exif_ifd.get(ExifTags.Base.SubsecTimeOriginal)),
        )

    pose: CameraPose | None = None
    try:
        for reader in (_campata_pose, _gpano_pose, _dji_pose):
            pose = reader(props, gps)
            if pose is not None:
                break
        if pose is None:
            pose = _phone_pose(gps, captured_at)
    except PoseInvalidError as exc:
        pose = None
        problems.append(str(exc))
    if pose is None and not problems:
        problems.append("no position in the metadata")
    return ImageMetadata(
        width_px=width,
        height_px=height,
        exif=exif_json,
        xmp=xmp_json,
        captured_at=captured_at,
        pose=pose,
        pose_problem="; ".join(problems) if pose is None else None,
        intrinsics=_intrinsics(*_upright_size(width, height, base), exif_ifd, props),
        make=_ascii(base.get(ExifTags.Base.Make)),
        model=_ascii(base.get(ExifTags.Base.Model)),
    )
