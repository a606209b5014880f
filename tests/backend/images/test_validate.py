"""JPEG validation and renditions: limits from the headers, DCT-scaled web copies, thumbnails."""

from __future__ import annotations

import io

import piexif
import pytest
from PIL import Image

from campata.images.validate import (
    CorruptJpegError,
    EmptyImageError,
    ImageTooLargeError,
    NotJpegError,
    TooManyPixelsError,
    TruncatedJpegError,
    make_renditions,
    open_jpeg,
    web_scale,
)

from .conftest import declare_size, jpeg_bytes

LIMITS = {"max_bytes": 10_000_000, "max_pixels": 80_000_000}


def test_the_web_copy_is_the_largest_dct_scale_within_1280_pixels():
    assert web_scale(1280, 960) == 1
    assert web_scale(2309, 1732) == 2  # 4 megapixels -> 1155 x 866
    assert web_scale(4000, 2250) == 4  # 9 megapixels -> 1000 x 563
    assert web_scale(8000, 6000) == 8


def test_renditions_of_a_4_megapixel_photo():
    data = jpeg_bytes(size=(2309, 1732))
    r = make_renditions(open_jpeg(data, **LIMITS))
    assert r.web_size_px == (1155, 866)
    assert max(r.thumb_size_px) == 256
    assert Image.open(io.BytesIO(r.web_jpeg)).size == (1155, 866)


def test_renditions_are_turned_upright_by_the_exif_orientation():
    exif = piexif.dump({"0th": {piexif.ImageIFD.Orientation: 6}})
    r = make_renditions(open_jpeg(jpeg_bytes(size=(64, 48), exif=exif), **LIMITS))
    assert r.web_size_px == (48, 64)


def test_a_pixel_bomb_is_refused_from_its_header_before_any_decoding():
    # The bomb's image data is that of a 64 x 48 photo: decoding it would fail as truncated, so a
    # TooManyPixelsError shows the header check came first.
    bomb = declare_size(jpeg_bytes(), 20_000, 20_000)
    with pytest.raises(TooManyPixelsError):
        open_jpeg(bomb, **LIMITS)


def test_the_pixel_limit_is_the_configured_one():
    with pytest.raises(TooManyPixelsError):
        open_jpeg(jpeg_bytes(size=(100, 100)), max_bytes=10_000_000, max_pixels=9_999)
    open_jpeg(jpeg_bytes(size=(100, 100)), max_bytes=10_000_000, max_pixels=10_000)


@pytest.mark.parametrize(
    ("data", "error"),
    [
        (b"", EmptyImageError),
        (b"GIF89a....", NotJpegError),
        (b"\x89PNG\r\n\x1a\n\0\0\0\rIHDR", NotJpegError),
        (b"\xff\xd8\xff" + b"\0" * 20, CorruptJpegError),
    ],
)
def test_what_is_not_a_jpeg_is_refused_by_type(data, error):
    with pytest.raises(error):
        open_jpeg(data, **LIMITS)


def test_the_byte_limit_is_checked_first():
    with pytest.raises(ImageTooLargeError):
        open_jpeg(jpeg_bytes(), max_bytes=100, max_pixels=80_000_000)


def test_a_truncated_jpeg_is_refused_when_decoded():
    data = jpeg_bytes(size=(640, 480), quality=95)
    image = open_jpeg(data[: len(data) // 2], **LIMITS)
    with pytest.raises(TruncatedJpegError):
        make_renditions(image)
