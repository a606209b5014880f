"""Builders of test JPEGs: real encodes by Pillow, EXIF by piexif, byte surgery for corrupt files."""

from __future__ import annotations

import io
import math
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


# ---- photos with a Campata pose, and a platform with the demo viaduct ------------------------------

import shutil  # noqa: E402
import time  # noqa: E402
from pathlib import Path  # noqa: E402

CAMPATA_NS = "https://w3id.org/campata/ns#"


def campata_xmp(lat, lon, alt, q, *, width=64, height=48, hfov=60.0, mode="rtk", pos_unc=0.02, head_unc=0.5,
                capture="2026-12-14T10:21:07.250Z") -> bytes:
    """An XMP packet in the pose format (backend/campata/images/format.py), for tests that need
    photos at chosen poses; the client's writer is checked against the same reader by the vectors."""
    fx = width / (2 * math.tan(math.radians(hfov) / 2))
    attrs = {
        "campata:PoseVersion": "1", "campata:Latitude": repr(lat), "campata:Longitude": repr(lon),
        "campata:AltitudeMsl": repr(alt), "campata:CameraToEnuQx": repr(q["x"]), "campata:CameraToEnuQy": repr(q["y"]),
        "campata:CameraToEnuQz": repr(q["z"]), "campata:CameraToEnuQw": repr(q["w"]),
        "campata:ImageWidth": str(width), "campata:ImageHeight": str(height), "campata:Fx": repr(fx),
        "campata:Fy": repr(fx), "campata:Cx": repr(width / 2), "campata:Cy": repr(height / 2),
        "campata:RegistrationMode": mode, "campata:PositionUncertaintyM": repr(pos_unc),
        "campata:HeadingUncertaintyDeg": repr(head_unc), "campata:CaptureTime": capture,
    }
    body = " ".join(f'{k}="{v}"' for k, v in attrs.items())
    return (
        '<?xpacket begin="\ufeff" id="W5M0MpCehiHzreSzNTczkc9d"?><x:xmpmeta xmlns:x="adobe:ns:meta/">'
        '<rdf:RDF xmlns:rdf="http://www.w3.org/1999/02/22-rdf-syntax-ns#">'
        f'<rdf:Description rdf:about="" xmlns:campata="{CAMPATA_NS}" {body}/></rdf:RDF></x:xmpmeta>'
        '<?xpacket end="w"?>'
    ).encode()


def posed_jpeg(lat, lon, alt, q, *, seed=0, size=(64, 48), **kw) -> bytes:
    """A JPEG at a pose; ``seed`` changes the pixels so that each test photo has its own hash."""
    image = Image.new("RGB", size, (seed * 37 % 256, seed * 91 % 256, 120))
    out = io.BytesIO()
    image.save(out, format="JPEG", quality=90, xmp=campata_xmp(lat, lon, alt, q, width=size[0], height=size[1], **kw))
    return out.getvalue()


def _build_demo(data_dir: Path) -> dict:
    from campata.config import Settings
    from campata.demo.viaduct import write_viaduct
    from campata.platform import open_platform
    from campata.services import models as model_service
    from campata.services import scenes as scene_service
    from campata.services.uploads import spool_file

    settings = Settings(data_dir=data_dir, secret_key="an-images-test-pepper")
    platform = open_platform(settings, start_jobs=True, isolate_jobs=False)
    try:
        scene, _ = scene_service.ensure_scene(platform, "Volto Santo")
        empty, _ = scene_service.ensure_scene(platform, "Empty scene")
        path = write_viaduct(data_dir.parent / "viaduct.ifc", spans=2)
        with open(path, "rb") as f:
            received = spool_file(f, platform.tmp_dir, settings.max_ifc_upload_bytes, path.name)
        model, _ = model_service.import_file(platform, scene.id, received, name="Volto Santo viaduct")
        deadline = time.monotonic() + 120
        while not platform.index.get_job(model.job_id).finished:
            assert time.monotonic() < deadline, "the demo model did not parse in time"
            time.sleep(0.1)
        model = platform.index.get_model(model.id)
        assert model.status == "ready", model.message
        return {"scene_id": scene.id, "empty_scene_id": empty.id, "model_id": model.id,
                "georeference": model.georeference}
    finally:
        platform.close()


@pytest.fixture(scope="session")
def demo_template(tmp_path_factory):
    root = tmp_path_factory.mktemp("images-demo")
    info = _build_demo(root / "data")
    return root / "data", info


@pytest.fixture
def demo_data(demo_template, tmp_path):
    """A fresh copy of a platform data directory holding the 2-span demo viaduct in 'Volto Santo'."""
    template, info = demo_template
    data_dir = tmp_path / "data"
    shutil.copytree(template, data_dir)
    return data_dir, dict(info)
