"""The pose-in-image-metadata format (version 1): names shared by the writer and the reader.

A JPEG written by Campata's AR page carries, after SOI (and the JFIF APP0 when the encoder wrote one):

1. an APP1 ``Exif\\0\\0`` segment: a little-endian TIFF header, IFD0 (Software, DateTime, ExifIFD
   and GPSInfo pointers), the Exif IFD (ExifVersion 0232, DateTimeOriginal, SubSecTimeOriginal,
   OffsetTimeOriginal "+00:00", PixelX/YDimension) and the GPS IFD (EXIF 2.32, 4.6.6):
   GPSVersionID 2.3.0.0; GPSLatitudeRef/GPSLatitude and GPSLongitudeRef/GPSLongitude as
   degrees/1, minutes/1, seconds/10^6; GPSAltitudeRef 0|1 and GPSAltitude (MSL) in mm/1000;
   GPSTimeStamp (UTC h/1, m/1, s*1000/1000); GPSImgDirectionRef "T" and GPSImgDirection (true
   heading of the optical axis, 1/100 deg); GPSMapDatum "WGS-84"; GPSDateStamp "YYYY:MM:DD";
   GPSHPositioningError (1-sigma horizontal, mm/1000);
2. an APP1 XMP packet (``http://ns.adobe.com/xap/1.0/\\0``) with one ``rdf:Description`` holding, as
   attributes, GPano PoseHeadingDegrees/PosePitchDegrees/PoseRollDegrees and the Campata properties
   below in :data:`CAMPATA_XMP_NS` (prefix ``campata``). Numbers are decimal text with enough digits
   to round-trip an IEEE double (the JavaScript ``String(number)`` form).

The camera frame, the quaternion and the heading/pitch/roll convention: :mod:`campata.images.orientation`.
"""

from __future__ import annotations

from campata.vocab import CAMPATA
from campata.images.xmp import DJI_NS, GPANO_NS

CAMPATA_XMP_NS = CAMPATA
"""https://w3id.org/campata/ns# (the product vocabulary), prefix ``campata``."""
FORMAT_VERSION = "1"

POSE_VERSION = "PoseVersion"
LATITUDE = "Latitude"
"""WGS-84 latitude, decimal degrees, full double precision."""
LONGITUDE = "Longitude"
ALTITUDE_MSL = "AltitudeMsl"
"""Metres above mean sea level."""
ALTITUDE_ELLIPSOID = "AltitudeEllipsoid"
"""Metres above the WGS-84 ellipsoid."""
QUATERNION = ("CameraToEnuQx", "CameraToEnuQy", "CameraToEnuQz", "CameraToEnuQw")
"""q_cameraToEnu (Hamilton, scalar last in these names; see orientation.py)."""
IMAGE_WIDTH = "ImageWidth"
IMAGE_HEIGHT = "ImageHeight"
"""Pixel size the intrinsics refer to."""
FX, FY, CX, CY = "Fx", "Fy", "Cx", "Cy"
"""Pinhole intrinsics in pixels (u right, v down)."""
HFOV_DEG, VFOV_DEG = "HfovDeg", "VfovDeg"
"""Field of view, when no intrinsics are known."""
REGISTRATION_MODE = "RegistrationMode"
"""rtk | vio-only | aligning | gnss | manual: the estimator state when the photo was taken."""
POSITION_UNCERTAINTY_M = "PositionUncertaintyM"
"""1-sigma horizontal position uncertainty, metres."""
VERTICAL_UNCERTAINTY_M = "VerticalUncertaintyM"
HEADING_UNCERTAINTY_DEG = "HeadingUncertaintyDeg"
TILT_UNCERTAINTY_DEG = "TiltUncertaintyDeg"
CAPTURE_TIME = "CaptureTime"
"""ISO 8601 UTC with milliseconds, e.g. 2026-12-14T10:21:07.250Z."""

REGISTRATION_MODES = ("rtk", "vio-only", "aligning", "gnss", "manual")

XMP_PREFIXES = {
    "campata": CAMPATA_XMP_NS,
    "GPano": GPANO_NS,
    "drone-dji": DJI_NS,
    "exif": "http://ns.adobe.com/exif/1.0/",
    "tiff": "http://ns.adobe.com/tiff/1.0/",
    "xmp": "http://ns.adobe.com/xap/1.0/",
    "xmpMM": "http://ns.adobe.com/xap/1.0/mm/",
    "dc": "http://purl.org/dc/elements/1.1/",
    "crs": "http://ns.adobe.com/camera-raw-settings/1.0/",
    "photoshop": "http://ns.adobe.com/photoshop/1.0/",
}
