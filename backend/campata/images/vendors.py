"""Drone vendors' camera orientation blocks in XMP, each turned into the camera-to-ENU rotation of
:mod:`campata.images.orientation` (heading clockwise from true North, pitch above the horizon, roll
clockwise seen from behind the camera).

Pure functions, used by :mod:`campata.images.reader`. Each block below states the vendor's own
convention and the test vector in ``tests/vectors/image-pose/vendors.json`` that pins it.

Two angle families occur:

- **camera attitude in NED** (DJI, Skydio, Parrot, Autel's later firmware): yaw, pitch, roll of the
  camera itself as a z-y-x (yaw-pitch-roll) sequence in North-East-Down, the camera's forward axis
  along the optical axis: pitch 0 at the horizon and -90 at nadir, roll about the optical axis,
  right side down positive. With ENU = (E, N, -D) this is the same rotation as our
  ``Rz(-heading) Rx(pitch) Ry(roll)``, so heading = yaw, pitch = pitch and roll = roll, exactly;
- **Pix4D's yaw, pitch, roll** (``Camera:Yaw/Pitch/Roll`` of http://pix4d.com/camera/1.0/, and
  senseFly's copy): the attitude of a body carrying a *nadir* camera whose image top points to the
  body's front (Pix4D, "Yaw, Pitch, Roll and Omega, Phi, Kappa angles", support article 202558969):
  yaw 0 with the image top to North, pitch 0 = nadir and 90 = looking forward, roll about the
  body's front axis. Body frame B = (front = image top, right = image right, down = optical axis), so
  ``R_cameraToEnu = P . Rz(yaw) Ry(pitch) Rx(roll) . P`` with P = [[0,1,0],[1,0,0],[0,0,-1]] (which
  both takes NED to ENU and our camera axes to B). Heading, pitch and roll follow from the matrix:
  for roll 0, heading = yaw and pitch = Camera:Pitch - 90.

Altitude: a block's AbsoluteAltitude is preferred to the Exif GPSAltitude, and its
RelativeAltitude (height above the take-off point) is kept apart. A GPSAltitude that its vendor
documents as a height above the WGS-84 ellipsoid (:data:`ELLIPSOIDAL_GPS_ALTITUDE`) is turned into
one above sea level with the EGM96 geoid (:mod:`campata.geo.geoid`), or, with no geoid model
installed, gives no altitude rather than one off by the geoid height (tens of metres).

Yaw reference: every vendor documents or writes the yaw against North (Parrot: "in NED"; DJI's
GimbalYawDegree is read against true North as Pix4D and OpenDroneMap read it); none states a
magnetic yaw, so no declination is applied.
"""

from __future__ import annotations

import math
import struct
from dataclasses import dataclass, field

import numpy as np

from campata.images.orientation import matrix_from_hpr
from campata.images.xmp import DJI_NS, PARROT_NS, PIX4D_CAMERA_NS, SENSEFLY_CAMERA_NS, SKYDIO_NS, XmpProperties

DRONE_HEADING_UNCERTAINTY_DEG = 3.0
"""Stated 1-sigma heading uncertainty of a drone gimbal's yaw (magnetometer plus gimbal encoder)."""
DJI_RTK_FIXED = 50
"""DJI ``RtkFlag`` of an RTK fixed solution (DJI Enterprise XMP); other values are float or GNSS only."""


class VendorBlockError(ValueError):
    """A vendor block that is present but states an impossible value (pitch 120, text for a number)."""


@dataclass(frozen=True)
class VendorAttitude:
    """One vendor block's camera orientation and what it says about the position."""

    source: str
    """drone-dji | drone-skydio | drone-parrot | pix4d-camera | drone-gimbal (the DJI layout in
    another namespace, as Autel's later firmware writes it) | drone-dji-makernotes."""
    r_cameraToEnu: np.ndarray
    hpr_deg: tuple[float, float, float] | None = None
    """The block's own heading, pitch, roll when they are ours already (camera attitude in NED): kept
    as written, so that a nadir photo keeps its yaw (orientation.py: heading and roll are not
    separable at pitch -90)."""
    altitude_msl_m: float | None = None
    """Absolute altitude the block states (DJI, Skydio AbsoluteAltitude), metres above sea level."""
    relative_altitude_m: float | None = None
    """Height above the take-off point (DJI, Skydio RelativeAltitude): never an altitude above sea level."""
    position_uncertainty_m: float | None = None
    vertical_uncertainty_m: float | None = None
    rtk_fixed: bool = False
    notes: tuple[str, ...] = field(default_factory=tuple)


def xmp_number(props: XmpProperties, ns: str, name: str) -> float | None:
    """A number property: decimal text ("+45.00") or a fraction ("845389/2097152", as Parrot writes)."""
    raw = props.get((ns, name))
    if raw is None or isinstance(raw, list) or raw.strip() == "":
        return None
    text = raw.strip()
    try:
        if "/" in text:
            num, den = text.split("/", 1)
            if float(den) == 0:
                raise VendorBlockError(f"XMP {name}={raw!r} has a zero denominator")
            value = float(num) / float(den)
        else:
            value = float(text)
    except ValueError as exc:
        raise VendorBlockError(f"XMP {name}={raw!r} is not a number") from exc
    if not math.isfinite(value):
        raise VendorBlockError(f"XMP {name} is not a finite number")
    return value


def _ned_attitude(source: str, yaw: float, pitch: float, roll: float) -> dict:
    """``r_cameraToEnu`` and ``hpr_deg`` of a camera attitude in NED (module docstring)."""
    if not -90.0 <= pitch <= 90.0:
        raise VendorBlockError(f"{source} pitch {pitch:g} is outside [-90, 90] degrees")
    roll = math.remainder(roll, 360.0)
    roll = 180.0 if roll == -180.0 else roll
    return {"r_cameraToEnu": matrix_from_hpr(yaw % 360.0, pitch, roll), "hpr_deg": (yaw % 360.0, pitch, roll)}


ELLIPSOIDAL_GPS_ALTITUDE = {
    "Skydio": ("X10", ("VT300-", "V100-")),
}
"""Exif Make -> (camera, Exif Model prefixes) of the cameras whose GPSAltitude is a height above the
WGS-84 ellipsoid although GPSAltitudeRef says "above sea level": Skydio X10 (its cameras' Models
VT300-L_93, VT300-Z_50, V100-L_40 ...; Skydio's "X10 RTK/PPK metadata overview": "GPSAltitude: WGS84
ellipsoidal", GPSAltitudeRef "Set to 0 / ASL"). Vector: ``skydio-x10-ellipsoidal-gps-altitude``."""


def ellipsoidal_gps_altitude(make: str | None, model: str | None) -> str | None:
    """The camera's name when its GPSAltitude is ellipsoidal (:data:`ELLIPSOIDAL_GPS_ALTITUDE`), else None."""
    for vendor, (camera, prefixes) in ELLIPSOIDAL_GPS_ALTITUDE.items():
        if (make or "").strip().lower() == vendor.lower() and (model or "").strip().startswith(prefixes):
            return f"{vendor} {camera} ({model.strip()}) writes it so"  # type: ignore[union-attr]
    return None


DJI_REVERSED_MOUNT_FLAGS = ("CamReverse", "GimbalReverse")
"""DJI flags (``drone-dji:CamReverse``, ``drone-dji:GimbalReverse``, 0 or 1) set when the camera or its
gimbal is mounted upside down: an upward gimbal on top of the airframe (Matrice 210/300 for the
undersides of bridge decks) or an inverted camera. DJI documents no convention for the gimbal angles
of such a mount (whether the pitch counts up or down from the horizon, whether the image's roll is
turned by 180 degrees), so a block with either flag set gives no orientation: the photo is placed as
one without a drone block (its Exif GPS, its GPano or GPSImgDirection if any), with a warning that
says why. A wrong placement is worse than none. Vector: ``dji-upward-gimbal-reversed``."""


def dji_reversed_mount(props: XmpProperties, ns: str = DJI_NS) -> str | None:
    """The first of :data:`DJI_REVERSED_MOUNT_FLAGS` set (nonzero) in namespace ``ns``, or None."""
    for name in DJI_REVERSED_MOUNT_FLAGS:
        if xmp_number(props, ns, name):
            return name
    return None


def _dji_layout(props: XmpProperties, ns: str, source: str) -> VendorAttitude | None:
    """DJI ``drone-dji``: GimbalYawDegree/GimbalPitchDegree/GimbalRollDegree, the gimbal (camera)
    attitude in NED (FlightYaw/Pitch/RollDegree are the airframe's and are not the camera's).
    AbsoluteAltitude above sea level, RelativeAltitude above the take-off point, RtkFlag (0 no
    position, 16 single point, 34 float, 50 fixed: DJI Zenmuse P1 user manual, XMP data list) and
    RtkStdLon/RtkStdLat/RtkStdHgt (1-sigma, metres) on RTK models, the receiver's own uncertainty
    whatever the flag. A mount flagged upside down (CamReverse, GimbalReverse) gives no orientation
    (:data:`DJI_REVERSED_MOUNT_FLAGS`). Vectors: ``dji-fc300s-brighton-beach``,
    ``dji-rtk-oblique-narrow``, ``dji-upward-gimbal-reversed``."""
    yaw = xmp_number(props, ns, "GimbalYawDegree")
    if yaw is None:
        return None
    if (flag := dji_reversed_mount(props, ns)) is not None:
        raise VendorBlockError(
            f"{source} {flag}=1: the camera is mounted upside down (an upward or inverted gimbal), and DJI documents"
            " no convention for its gimbal angles then: the block's orientation is not used")
    pitch = xmp_number(props, ns, "GimbalPitchDegree") or 0.0
    roll = xmp_number(props, ns, "GimbalRollDegree") or 0.0
    flag = xmp_number(props, ns, "RtkFlag")
    rtk = flag is not None and int(flag) == DJI_RTK_FIXED
    std = [xmp_number(props, ns, n) for n in ("RtkStdLon", "RtkStdLat")]
    return VendorAttitude(
        source=source,
        **_ned_attitude(source, yaw, pitch, roll),
        altitude_msl_m=xmp_number(props, ns, "AbsoluteAltitude"),
        relative_altitude_m=xmp_number(props, ns, "RelativeAltitude"),
        position_uncertainty_m=math.hypot(*std) if None not in std and any(std) else None,  # type: ignore[arg-type]
        vertical_uncertainty_m=xmp_number(props, ns, "RtkStdHgt") or None,
        rtk_fixed=rtk,
    )


def dji(props: XmpProperties) -> VendorAttitude | None:
    return _dji_layout(props, DJI_NS, "drone-dji")


def dji_layout_elsewhere(props: XmpProperties) -> VendorAttitude | None:
    """The DJI property names in another namespace (Autel's later firmware writes them with its own
    ``drone`` prefix). Vector: ``autel-drone-gimbal``."""
    ns = min((ns for ns, name in props if name == "GimbalYawDegree" and ns != DJI_NS), default=None)
    return None if ns is None else _dji_layout(props, ns, "drone-gimbal")


def skydio(props: XmpProperties) -> VendorAttitude | None:
    """Skydio ``drone-skydio``: the structure CameraOrientationNED {Yaw, Pitch, Roll}, the camera's
    attitude in NED (pitch negative below the horizon). CameraOrientationFLU is relative to the
    vehicle's own take-off frame (forward-left-up), not to North, so it never gives a heading.
    AbsoluteAltitude above sea level, RelativeAltitude above take-off. Vector: ``skydio-ned``."""
    yaw = xmp_number(props, SKYDIO_NS, "CameraOrientationNED/Yaw")
    if yaw is None:
        return None
    pitch = xmp_number(props, SKYDIO_NS, "CameraOrientationNED/Pitch") or 0.0
    roll = xmp_number(props, SKYDIO_NS, "CameraOrientationNED/Roll") or 0.0
    return VendorAttitude(
        source="drone-skydio",
        **_ned_attitude("drone-skydio", yaw, pitch, roll),
        altitude_msl_m=xmp_number(props, SKYDIO_NS, "AbsoluteAltitude"),
        relative_altitude_m=xmp_number(props, SKYDIO_NS, "RelativeAltitude"),
    )


def _pix4d_accuracy(props: XmpProperties) -> tuple[float | None, float | None]:
    """Camera:GPSXYAccuracy / GPSZAccuracy: 1-sigma horizontal / vertical GPS accuracy, metres
    (Parrot's photo metadata table; Pix4D's camera namespace)."""
    out = []
    for name in ("GPSXYAccuracy", "GPSZAccuracy"):
        value = None
        for ns in (PIX4D_CAMERA_NS, SENSEFLY_CAMERA_NS):
            value = xmp_number(props, ns, name)
            if value is not None:
                break
        out.append(value if value is not None and value > 0 else None)
    return out[0], out[1]


def parrot(props: XmpProperties) -> VendorAttitude | None:
    """Parrot ``drone-parrot``: CameraYawDegree/CameraPitchDegree/CameraRollDegree, "orientation of the
    camera, in degrees, in NED (north/east/down)" (Parrot's photo metadata documentation, ANAFI Ai;
    its example pitch -51.99 beside Camera:Pitch 38.01 shows the horizon at 0). The accuracies come from
    the Camera namespace Parrot writes beside it. Vector: ``parrot-anafi-ai``."""
    yaw = xmp_number(props, PARROT_NS, "CameraYawDegree")
    if yaw is None:
        return None
    pitch = xmp_number(props, PARROT_NS, "CameraPitchDegree") or 0.0
    roll = xmp_number(props, PARROT_NS, "CameraRollDegree") or 0.0
    xy, z = _pix4d_accuracy(props)
    return VendorAttitude(
        source="drone-parrot",
        **_ned_attitude("drone-parrot", yaw, pitch, roll),
        position_uncertainty_m=xy,
        vertical_uncertainty_m=z,
    )


_P = np.array([[0.0, 1.0, 0.0], [1.0, 0.0, 0.0], [0.0, 0.0, -1.0]])
"""NED -> ENU, and camera axes (x right, y up, z back) -> Pix4D body axes (front, right, down)."""


def _rx(a: float) -> np.ndarray:
    c, s = math.cos(a), math.sin(a)
    return np.array([[1.0, 0.0, 0.0], [0.0, c, -s], [0.0, s, c]])


def _ry(a: float) -> np.ndarray:
    c, s = math.cos(a), math.sin(a)
    return np.array([[c, 0.0, s], [0.0, 1.0, 0.0], [-s, 0.0, c]])


def _rz(a: float) -> np.ndarray:
    c, s = math.cos(a), math.sin(a)
    return np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])


def pix4d_matrix(yaw_deg: float, pitch_deg: float, roll_deg: float) -> np.ndarray:
    """R_cameraToEnu of Pix4D yaw, pitch, roll (module docstring).

    >>> from campata.images.orientation import hpr_from_matrix
    >>> [round(v, 9) + 0.0 for v in hpr_from_matrix(pix4d_matrix(146.5, 38.0, 0.0))]
    [146.5, -52.0, 0.0]
    """
    r_nedFromBody = _rz(math.radians(yaw_deg)) @ _ry(math.radians(pitch_deg)) @ _rx(math.radians(roll_deg))
    return _P @ r_nedFromBody @ _P


def pix4d_camera(props: XmpProperties) -> VendorAttitude | None:
    """Pix4D ``Camera:Yaw/Pitch/Roll`` (or senseFly's namespace), pitch 0 at nadir (module docstring).
    Written by Parrot beside drone-parrot, by Autel's earlier firmware, by senseFly and by tools that
    prepare images for Pix4D. Vectors: ``pix4d-camera-oblique``, ``pix4d-camera-nadir-rolled``."""
    for ns in (PIX4D_CAMERA_NS, SENSEFLY_CAMERA_NS):
        yaw = xmp_number(props, ns, "Yaw")
        if yaw is None:
            continue
        pitch = xmp_number(props, ns, "Pitch") or 0.0
        roll = xmp_number(props, ns, "Roll") or 0.0
        if not -180.0 <= pitch <= 180.0:
            raise VendorBlockError(f"Camera:Pitch {pitch:g} is outside [-180, 180] degrees")
        xy, z = _pix4d_accuracy(props)
        return VendorAttitude(
            source="pix4d-camera",
            r_cameraToEnu=pix4d_matrix(yaw, pitch, roll),
            position_uncertainty_m=xy,
            vertical_uncertainty_m=z,
        )
    return None


DJI_MAKERNOTE_TAGS = {0x09: "CameraPitch", 0x0A: "CameraYaw", 0x0B: "CameraRoll"}
"""DJI maker notes (exiftool's DJI table: an IFD of FLOATs; 0x06-0x08 are the airframe's Pitch, Yaw,
Roll, 0x09-0x0B the camera's)."""
TIFF_FLOAT = 11


def dji_makernotes(make: str | None, makernote: bytes | None, little_endian: bool) -> VendorAttitude | None:
    """The camera attitude in a DJI photo's maker notes (Exif MakerNote 0x927C), for DJI photos
    without the drone-dji XMP block: CameraYaw/CameraPitch/CameraRoll, the same NED gimbal angles
    as drone-dji's (the public sample DJI_0018.JPG carries both, equal to float32 precision: yaw 45,
    pitch -89.9, roll 0). The IFD's FLOATs sit in their 12-byte entries, so no offset is followed."""
    if not make or not make.upper().startswith("DJI") or not makernote or len(makernote) < 2:
        return None
    order = "<" if little_endian else ">"
    (count,) = struct.unpack_from(order + "H", makernote, 0)
    if count > 64 or 2 + 12 * count > len(makernote):
        return None
    found: dict[str, float] = {}
    for i in range(count):
        tag, kind, n = struct.unpack_from(order + "HHI", makernote, 2 + 12 * i)
        if tag in DJI_MAKERNOTE_TAGS and kind == TIFF_FLOAT and n == 1:
            (value,) = struct.unpack_from(order + "f", makernote, 2 + 12 * i + 8)
            if not math.isfinite(value):
                raise VendorBlockError(f"DJI maker note {DJI_MAKERNOTE_TAGS[tag]} is not a finite number")
            found[DJI_MAKERNOTE_TAGS[tag]] = float(value)
    if "CameraYaw" not in found:
        return None
    return VendorAttitude(
        source="drone-dji-makernotes",
        **_ned_attitude("drone-dji-makernotes", found["CameraYaw"], found.get("CameraPitch", 0.0),
                        found.get("CameraRoll", 0.0)),
    )


VENDOR_BLOCKS = (dji, skydio, parrot, pix4d_camera, dji_layout_elsewhere)
"""Precedence: the vendor's own camera block first (DJI, Skydio, Parrot: the gimbal's attitude as the
flight controller states it), then the Pix4D angles (often written by a converter from the same
data), then the DJI layout under another prefix. A photo rarely carries two; when it does and
they disagree by more than :data:`DISAGREEMENT_DEG`, the reader says so."""

DISAGREEMENT_DEG = 2.0
"""Two blocks whose orientations differ by more than this (rotation angle) are reported."""


def vendor_attitudes(
    props: XmpProperties, makernote: tuple[str | None, bytes | None, bool] = (None, None, True)
) -> tuple[list[VendorAttitude], list[str]]:
    """Every vendor block present, in :data:`VENDOR_BLOCKS` order and then DJI's maker notes
    (``makernote``: Make, the MakerNote bytes, whether the Exif is little-endian), and the problems of
    those that state impossible values (such a block is skipped, the others still count)."""
    found: list[VendorAttitude] = []
    problems: list[str] = []
    # the maker notes repeat the XMP gimbal angles: a mount the XMP says is upside down is not read there either
    makernotes = (lambda _props: None) if dji_reversed_mount(props) else (lambda _props: dji_makernotes(*makernote))
    for read in (*VENDOR_BLOCKS, makernotes):
        try:
            attitude = read(props)
        except VendorBlockError as exc:
            problems.append(str(exc))
            continue
        if attitude is not None:
            found.append(attitude)
    return found, problems
