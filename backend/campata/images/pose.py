"""The camera pose and intrinsics of a photo, as read from its metadata.

Value objects shared by the reader (:mod:`campata.images.reader`), placement, element linking and the
API. Frames and angle conventions: :mod:`campata.images.orientation`.
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass, field
from datetime import datetime
from typing import Literal

from campata.images.orientation import Quaternion

PoseSource = Literal[
    "campata-xmp", "drone-dji", "drone-skydio", "drone-parrot", "pix4d-camera", "drone-gimbal",
    "drone-dji-makernotes", "gpano", "exif-gps",
]
"""Which block of the metadata gave the orientation (:mod:`campata.images.reader`, in precedence order)."""
OrientationKnown = Literal["full", "heading", "none"]
"""``full``: heading, pitch and roll measured; ``heading``: only the heading (pitch and roll assumed
0, with :data:`UNKNOWN_TILT_UNCERTAINTY_DEG`); ``none``: a position without orientation."""

UNKNOWN_TILT_UNCERTAINTY_DEG = 30.0
"""Stated 1-sigma pitch/roll uncertainty when a photo says only its heading (a hand-held phone)."""


@dataclass(frozen=True)
class Intrinsics:
    """Pinhole intrinsics in pixels of an image ``width_px`` x ``height_px`` (pixel centres at +0.5;
    u to the right, v down; the principal point (cx, cy) in the same pixel coordinates)."""

    width_px: int
    height_px: int
    fx_px: float
    fy_px: float
    cx_px: float
    cy_px: float
    source: str
    """campata-xmp | campata-xmp-fov | drone-dji-calibrated | drone-skydio-calibrated | pix4d-camera |
    exif-focal-35mm | exif-focal-plane | default"""

    @property
    def hfov_deg(self) -> float:
        return math.degrees(2.0 * math.atan(self.width_px / (2.0 * self.fx_px)))

    @property
    def vfov_deg(self) -> float:
        return math.degrees(2.0 * math.atan(self.height_px / (2.0 * self.fy_px)))

    @classmethod
    def from_fov(cls, width_px: int, height_px: int, hfov_deg: float, vfov_deg: float | None, source: str) -> Intrinsics:
        fx = width_px / (2.0 * math.tan(math.radians(hfov_deg) / 2.0))
        fy = fx if vfov_deg is None else height_px / (2.0 * math.tan(math.radians(vfov_deg) / 2.0))
        return cls(width_px, height_px, fx, fy, width_px / 2.0, height_px / 2.0, source)

    def scaled_to(self, width_px: int, height_px: int) -> Intrinsics:
        """The same camera for the image as stored (the metadata may describe another size)."""
        if (width_px, height_px) == (self.width_px, self.height_px):
            return self
        sx, sy = width_px / self.width_px, height_px / self.height_px
        return Intrinsics(
            width_px, height_px, self.fx_px * sx, self.fy_px * sy, self.cx_px * sx, self.cy_px * sy, self.source
        )

    def turned_upright(self, orientation: int | None) -> Intrinsics:
        """The camera of the image as stored, for the image as shown after the Exif Orientation
        turns it (3: 180 deg; 6: 90 deg clockwise; 8: 90 deg counter-clockwise; TIFF 6.0 Orientation).
        A stored pixel (u, v) is shown at (H - v, u) for 6, (v, W - u) for 8, (W - u, H - v) for 3.
        Other values (1, none, the mirrored 2, 4, 5, 7) leave the camera as it is.

        >>> k = Intrinsics(64, 48, 50.0, 51.0, 30.0, 20.0, "campata-xmp").turned_upright(6)
        >>> (k.width_px, k.height_px, k.fx_px, k.fy_px, k.cx_px, k.cy_px)
        (48, 64, 51.0, 50.0, 28.0, 30.0)
        """
        w, h = self.width_px, self.height_px
        if orientation == 3:
            return Intrinsics(w, h, self.fx_px, self.fy_px, w - self.cx_px, h - self.cy_px, self.source)
        if orientation == 6:
            return Intrinsics(h, w, self.fy_px, self.fx_px, h - self.cy_px, self.cx_px, self.source)
        if orientation == 8:
            return Intrinsics(h, w, self.fy_px, self.fx_px, self.cy_px, w - self.cx_px, self.source)
        return self

    def to_json(self) -> dict:
        d = asdict(self)
        d["hfov_deg"] = self.hfov_deg
        d["vfov_deg"] = self.vfov_deg
        return d


@dataclass(frozen=True)
class CameraOffset:
    """Where the camera sits on the XR viewer, T_cameraToViewer (:mod:`campata.images.format`,
    "Camera offset"): the pose it belongs to is the camera's, this offset already applied."""

    t_cameraInViewer_m: tuple[float, float, float]
    q_cameraToViewer: Quaternion
    source: Literal["xr-camera", "assumed", "calibrated"]
    uncertainty_m: float
    """1-sigma of the camera's position about ``t_cameraInViewer_m`` (not in the pose's position
    uncertainty, which is the registration's)."""


@dataclass(frozen=True)
class CameraPose:
    """Geographic 6-DoF pose of the camera when the photo was taken."""

    latitude_deg: float
    longitude_deg: float
    altitude_m: float | None
    """Height above mean sea level."""
    source: PoseSource
    registration_mode: str
    """rtk | vio-only | aligning | gnss | manual (Campata), drone-gnss | drone-rtk, phone-gnss, camera-gnss."""
    position_uncertainty_m: float
    """1-sigma horizontal position uncertainty."""
    orientation: OrientationKnown
    q_cameraToEnu: Quaternion | None = None
    heading_deg: float | None = None
    pitch_deg: float | None = None
    roll_deg: float | None = None
    heading_uncertainty_deg: float | None = None
    tilt_uncertainty_deg: float | None = None
    vertical_uncertainty_m: float | None = None
    altitude_ellipsoid_m: float | None = None
    relative_altitude_m: float | None = None
    """Height above the take-off point (drones)."""
    heading_reference: Literal["true", "magnetic-corrected"] | None = None
    magnetic_declination_deg: float | None = None
    camera_offset: CameraOffset | None = None
    """How the camera's pose was had from the XR viewer's (Campata photos that state it)."""
    notes: tuple[str, ...] = field(default_factory=tuple)

    def to_json(self) -> dict:
        d = asdict(self)
        d["notes"] = list(self.notes)
        return d


@dataclass(frozen=True)
class ImageMetadata:
    """Everything the reader got out of one JPEG."""

    width_px: int
    height_px: int
    exif: dict
    """Every EXIF tag by name, JSON-able (rationals as floats, or null for a zero denominator)."""
    xmp: dict
    """Every simple XMP property as ``prefix:Name``."""
    captured_at: datetime | None
    """Capture time, timezone-aware UTC when the file states its zone; a naive local time (zone
    unknown) when not; None when the photo states none (:mod:`campata.images.capture_time`)."""
    pose: CameraPose | None
    pose_problem: str | None
    """Why no pose: 'no position in the metadata' or what was invalid (the photo is kept, unregistered)."""
    intrinsics: Intrinsics
    make: str | None = None
    model: str | None = None
    captured_at_source: str | None = None
    """Which tag gave the capture time (:class:`campata.images.capture_time.CaptureTime`)."""
    warnings: tuple[str, ...] = ()
    """What the reader doubted: a stale GPS fix time, a time without zone, a malformed tag ignored."""
