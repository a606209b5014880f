"""Builders of test JPEGs: real encodes by Pillow, EXIF by piexif, byte surgery for corrupt files."""

from __future__ import annotations

import io
import struct

import piexif
import pytest
from PIL import Image


def jpeg_bytes(size=(64, 48), exif: bytes | None = None, quality=85, xmp: bytes | None = None) -> bytes:
    image = Image.new("RGB", size, (90, 120, 150))
    for x in range(0, size[0], 8):
        for y in range(0, size[1], 8):
            image.putpixel((x, y), (255, (x * 7) % 256, (y * 5) % 256))
    out = io.BytesIO()
    kwargs = {"quality": quality}
    if exif is not None:
        kwargs["exif"] = exif
    if xmp is not None:
        kwargs["xmp"] = xmp
    image.save(out, format="JPEG", **kwargs)
    return out.getvalue()


def gps_exif(lat=((40, 1), (52, 1), (912, 100)), lat_ref=b"N", lon=((14, 1), (15, 1), (2676, 100)), lon_ref=b"E",
             alt=(125, 10), direction=None, direction_ref=b"T", extra=None) -> bytes:
    gps = {
        piexif.GPSIFD.GPSVersionID: (2, 3, 0, 0),
        piexif.GPSIFD.GPSLatitudeRef: lat_ref,
        piexif.GPSIFD.GPSLatitude: lat,
        piexif.GPSIFD.GPSLongitudeRef: lon_ref,
        piexif.GPSIFD.GPSLongitude: lon,
        piexif.GPSIFD.GPSAltitudeRef: 0,
        piexif.GPSIFD.GPSAltitude: alt,
    }
    if direction is not None:
        gps[piexif.GPSIFD.GPSImgDirection] = direction
        gps[piexif.GPSIFD.GPSImgDirectionRef] = direction_ref
    gps.update(extra or {})
    return piexif.dump({"0th": {piexif.ImageIFD.Make: b"TestCam"}, "Exif": {}, "GPS": gps})


def break_gps_pointer(exif: bytes) -> bytes:
    """Point IFD0's GPSInfo entry far past the end of the TIFF data."""
    assert exif.startswith(b"Exif\x00\x00")
    tiff = bytearray(exif[6:])
    endian = "<" if tiff[:2] == b"II" else ">"
    ifd0 = struct.unpack(endian + "I", tiff[4:8])[0]
    count = struct.unpack(endian + "H", tiff[ifd0 : ifd0 + 2])[0]
    for i in range(count):
        entry = ifd0 + 2 + 12 * i
        tag = struct.unpack(endian + "H", tiff[entry : entry + 2])[0]
        if tag == 0x8825:
            tiff[entry + 8 : entry + 12] = struct.pack(endian + "I", 0x00FFFFF0)
            return b"Exif\x00\x00" + bytes(tiff)
    raise AssertionError("no GPS pointer")


def declare_size(jpeg: bytes, width: int, height: int) -> bytes:
    """Rewrite the SOF frame header to declare another size (a decompression bomb when large)."""
    data = bytearray(jpeg)
    p = 2
    while p < len(data):
        marker = data[p + 1]
        length = struct.unpack(">H", data[p + 2 : p + 4])[0]
        if marker in (0xC0, 0xC1, 0xC2):
            data[p + 5 : p + 9] = struct.pack(">HH", height, width)
            return bytes(data)
        p += 2 + length
    raise AssertionError("no SOF")


@pytest.fixture
def make_jpeg():
    return jpeg_bytes
