"""Child process of :class:`campata.ifc2rdf.geometry.BoxesJob`: meshes one IFC file's elements
and saves their bounding boxes.

Run as ``python -m campata.ifc2rdf.boxes_worker IFC_PATH THREADS OUT.npz``; writes arrays ``ids``
(entity ids) and ``boxes`` ((N, 6): min xyz, max xyz in metres) to OUT.npz, exit status 0.
"""

from __future__ import annotations

import sys

import ifcopenshell
import numpy as np

from campata.ifc2rdf.geometry import _iterate_boxes
from campata.ifc2rdf.spatial import physical_elements


def main(argv: list[str]) -> int:
    path, threads, out = argv[0], int(argv[1]), argv[2]
    ifc_file = ifcopenshell.open(path)
    boxes = _iterate_boxes(ifc_file, physical_elements(ifc_file), threads)
    ids = np.fromiter(boxes.keys(), dtype=np.int64, count=len(boxes))
    values = np.array([np.concatenate(b) for b in boxes.values()], dtype=np.float64).reshape(-1, 6)
    with open(out, "wb") as fh:
        np.savez(fh, ids=ids, boxes=values)
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
