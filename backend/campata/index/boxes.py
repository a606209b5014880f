"""Element boxes as a lake object (gzip JSON), so the index can be rebuilt without re-parsing IFC.

>>> from types import SimpleNamespace as B
>>> data = encode_boxes([B(global_id="a", ifc_class="IfcPier", name="P1", min_xyz=(0, 0, 0), max_xyz=(1, 2, 3))])
>>> decode_boxes(data)
[{'global_id': 'a', 'ifc_class': 'IfcPier', 'name': 'P1', 'min_xyz': [0.0, 0.0, 0.0], 'max_xyz': [1.0, 2.0, 3.0]}]
"""

from __future__ import annotations

import gzip
import json
from collections.abc import Iterable
from typing import Any

FORMAT = "campata-element-boxes/1"


def encode_boxes(boxes: Iterable[Any]) -> bytes:
    rows = [
        [b.global_id, b.ifc_class, b.name, *map(float, b.min_xyz), *map(float, b.max_xyz)] for b in boxes
    ]
    doc = {"format": FORMAT, "columns": ["global_id", "ifc_class", "name", "min_x", "min_y", "min_z",
                                         "max_x", "max_y", "max_z"], "rows": rows}
    return gzip.compress(json.dumps(doc, separators=(",", ":")).encode(), compresslevel=6, mtime=0)


def decode_boxes(data: bytes) -> list[dict[str, Any]]:
    doc = json.loads(gzip.decompress(data))
    if doc.get("format") != FORMAT:
        raise ValueError(f"not an element-boxes object: format {doc.get('format')!r}")
    return [
        {"global_id": r[0], "ifc_class": r[1], "name": r[2], "min_xyz": [float(v) for v in r[3:6]],
         "max_xyz": [float(v) for v in r[6:9]]}
        for r in doc["rows"]
    ]
