"""The pose-in-image-metadata format (version 1): the specification, and the names shared by the
writer (``frontend/src/imagepose/writer.ts``) and the reader (:mod:`campata.images.reader`).

Segments
--------
A JPEG written by Campata's AR page carries, after SOI (and the JFIF APP0 when the encoder wrote one):

1. APP1 ``Exif\0\0`` + a little-endian TIFF structure (TIFF 6.0; CIPA DC-008 Exif 2.32):

   - IFD0: XResolution/YResolution 72/1, ResolutionUnit 2, Software, DateTime (UTC),
     YCbCrPositioning 1, ExifIFDPointer, GPSInfoIFDPointer;
   - Exif IFD: ExifVersion "0232", DateTimeOriginal (UTC), OffsetTimeOriginal "+00:00",
     SubSecTimeOriginal (milliseconds), ComponentsConfiguration 1 2 3 0, FlashpixVersion "0100",
     ColorSpace 1, PixelXDimension/PixelYDimension (from the frame header);
   - GPS IFD (Exif 2.32, 4.6.6): GPSVersionID 2.3.0.0; GPSLatitudeRef N|S, GPSLatitude
     degrees/1, minutes/1, seconds/10^6; GPSLongitudeRef E|W, GPSLongitude likewise;
     GPSAltitudeRef 0|1 (above/below sea level) and GPSAltitude |MSL height| in mm/1000;
     GPSTimeStamp UTC h/1, m/1, s.mmm*1000/1000; GPSImgDirectionRef "T" and GPSImgDirection = the
     true heading of the optical axis in 1/100 deg (359.995 and above round to 0); GPSMapDatum
     "WGS-84"; GPSDateStamp "YYYY:MM:DD" (UTC); GPSHPositioningError = 1-sigma horizontal position
     uncertainty in mm/1000.

2. APP1 ``http://ns.adobe.com/xap/1.0/\0`` + an XMP packet with one ``rdf:Description`` whose
   attributes are GPano PoseHeadingDegrees/PosePitchDegrees/PoseRollDegrees and the Campata
   properties below, in the namespace :data:`CAMPATA_XMP_NS` (prefix ``campata``). Numbers are
   decimal text that round-trips an IEEE double (JavaScript ``String(number)``). Required:
   PoseVersion, Latitude, Longitude, AltitudeMsl, CameraToEnuQx/Qy/Qz/Qw, ImageWidth, ImageHeight,
   either Fx/Fy/Cx/Cy or HfovDeg/VfovDeg, RegistrationMode, PositionUncertaintyM,
   HeadingUncertaintyDeg, CaptureTime. Optional: AltitudeEllipsoid, VerticalUncertaintyM,
   TiltUncertaintyDeg, and the camera offset group below (all of it or none).

Camera offset
-------------
The pose is the camera's. When the AR page's camera is not the XR viewer the registration tracks
(a getUserMedia photo), the pose was had from the viewer's through T_cameraToViewer, stated as
CameraInViewerX/Y/Z (the camera's origin in the viewer frame, metres: x right, y up, z backwards),
CameraToViewerQx/Qy/Qz/Qw (camera axes -> viewer axes), CameraOffsetSource (:data:`CAMERA_OFFSET_SOURCES`)
and CameraOffsetUncertaintyM (1-sigma of the camera's position about that offset, metres; it is not
part of PositionUncertaintyM, which is the registration's). The viewer's pose is therefore
``p_viewer = p_camera - R(q_cameraToEnu) R(q_cameraToViewer)^T t_cameraInViewer`` and
``q_viewerToEnu = q_cameraToEnu * conj(q_cameraToViewer)``. A reader that turns the camera frame
with the image (Exif Orientation, below) turns ``q_cameraToViewer`` with it.

A camera's JPEG that has Exif and XMP of its own keeps them: the pose is merged in. Its TIFF
structure stays byte for byte (in its own byte order) with new IFD0, Exif and GPS IFDs appended:
IFD0 and the Exif IFD keep every entry (Make, Model, Orientation, exposure, MakerNotes, the IFD1
thumbnail) and gain only the tags below they lack (the capture-time group only when the camera wrote
no DateTimeOriginal); the GPS IFD is the pose's. Its XMP packet keeps every property but an earlier
GPano pose and Campata properties, and gains one rdf:Description with the pose. A Multi-Picture
Format index (APP2 "MPF") is updated so that images appended after the primary one are still found.

Camera frame and angles
-----------------------
Camera frame = the WebXR viewer axes (x right, y up, -z along the optical axis); the quaternion
rotates camera coordinates into ENU at the camera (``v_enu = R(q) v_camera``). Heading (clockwise
from true North, [0, 360)), pitch (optical axis above the horizon, [-90, 90]) and roll (camera turned
clockwise seen from behind, (-180, 180]) are derived from it with
``R = Rz(-heading) Rx(pitch) Rx(90 deg) Rz(-roll)``; see :mod:`campata.images.orientation`, which also
states the vertical-axis convention. GPano and GPSImgDirection carry those derived values; the
quaternion is authoritative.

Intrinsics
----------
Pinhole, pixels, u right and v down from the top-left corner of the image as stored, for an image of
ImageWidth x ImageHeight (a reader scales them to the stored size). The camera frame of the quaternion
is that of the image as stored too: in a camera's JPEG whose Exif Orientation turns the image for
display (3, 6, 8), the reader turns intrinsics and camera frame with it
(:meth:`campata.images.pose.Intrinsics.turned_upright`, :data:`campata.images.reader.UPRIGHT_TURN_DEG`).

Reading order
-------------
Campata XMP, else a drone vendor's camera block (DJI drone-dji gimbal angles, Skydio
CameraOrientationNED, Parrot drone-parrot Camera*Degree, Pix4D Camera:Yaw/Pitch/Roll, the DJI
layout under another prefix, DJI's maker notes; conventions in :mod:`campata.images.vendors`) with
the GPS position,
else GPano + GPS position, else GPS position + GPSImgDirection (heading only, level assumed with a
stated 30 deg tilt uncertainty; a magnetic heading is corrected with the World Magnetic Model), else
GPS position alone (orientation ``none``). Blocks of the same photo that disagree are reported in
the pose's notes. The stated uncertainties of third-party sources are the constants of
:mod:`campata.images.reader`; capture times follow :mod:`campata.images.capture_time`. Invalid
values (latitude 91, a zero denominator, a broken IFD offset) give no pose and a reason; the photo
is kept as "unregistered".
"""

from __future__ import annotations

from campata.vocab import CAMPATA
from campata.images.xmp import DJI_NS, GPANO_NS, PARROT_NS, PIX4D_CAMERA_NS, SENSEFLY_CAMERA_NS, SKYDIO_NS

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

CAMERA_IN_VIEWER = ("CameraInViewerX", "CameraInViewerY", "CameraInViewerZ")
"""t_cameraInViewer, metres in the XR viewer frame."""
CAMERA_TO_VIEWER_Q = ("CameraToViewerQx", "CameraToViewerQy", "CameraToViewerQz", "CameraToViewerQw")
CAMERA_OFFSET_SOURCE = "CameraOffsetSource"
CAMERA_OFFSET_UNCERTAINTY_M = "CameraOffsetUncertaintyM"
CAMERA_OFFSET_SOURCES = ("xr-camera", "assumed", "calibrated")
"""xr-camera: the XR view's own camera image (zero offset by definition); assumed: a camera the
runtime does not track, taken to sit where stated; calibrated: measured for the device."""

REGISTRATION_MODES = ("rtk", "vio-only", "aligning", "gnss", "manual")

XMP_PREFIXES = {
    "campata": CAMPATA_XMP_NS,
    "GPano": GPANO_NS,
    "drone-dji": DJI_NS,
    "drone-skydio": SKYDIO_NS,
    "drone-parrot": PARROT_NS,
    "Camera": PIX4D_CAMERA_NS,
    "senseFly-Camera": SENSEFLY_CAMERA_NS,
    "exif": "http://ns.adobe.com/exif/1.0/",
    "tiff": "http://ns.adobe.com/tiff/1.0/",
    "xmp": "http://ns.adobe.com/xap/1.0/",
    "xmpMM": "http://ns.adobe.com/xap/1.0/mm/",
    "dc": "http://purl.org/dc/elements/1.1/",
    "crs": "http://ns.adobe.com/camera-raw-settings/1.0/",
    "photoshop": "http://ns.adobe.com/photoshop/1.0/",
}
