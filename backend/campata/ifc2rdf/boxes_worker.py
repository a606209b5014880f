"""Child process of :class:`campata.ifc2rdf.geometry.BoxesJob`: meshes one IFC file's elements
and saves their bounding boxes.

Run as ``python -m campata.ifc2rdf.boxes_worker IFC_PATH THREADS OUT.npz PARENT_PID``; writes
arrays ``ids`` (entity ids) and ``boxes`` ((N, 6): min xyz, max xyz in metres) to OUT.npz, exit
status 0. On Linux it asks to be killed when its parent dies (prctl PR_SET_PDEATHSIG), and exits
at once if the parent is already gone.
"""

from __future__ import annotations

import os
import signal
import sys

import ifcopenshell
import numpy as np

from campata.ifc2rdf.geometry import _iterate_boxes
from campata.ifc2rdf.spatial import physical_elements


def _die_with_parent(parent_pid: int) -> None:
    """prctl(PR_SET_PDEATHSIG, SIGKILL) (Linux prctl(2)); then, closing the race with a parent
    that died before the call, exit if we have been re-parented already."""
    try:
        import ctypes

        pr_set_pdeathsig = 1
        ctypes.CDLL(None, use_errno=True).prctl(pr_set_pdeathsig, signal.SIGKILL, 0, 0, 0)
    except (OSError, AttributeError):
        pass
    if os.getppid() != parent_pid:
        sys.exit(3)


def main(argv: list[str]) -> int:
    path, threads, out = argv[0], int(argv[1]), argv[2]
    if len(argv) > 3:
        _die_with_parent(int(argv[3]))
    ifc_file = ifcopenshell.open(path)
    boxes = _iterate_boxes(ifc_file, physical_elements(ifc_file), threads)
    ids = np.fromiter(boxes.keys(), dtype=np.int64, count=len(boxes))
    values = np.array([np.concatenate(b) for b in boxes.values()], dtype=np.float64).reshape(-1, 6)
    with open(out, "wb") as fh:
        np.savez(fh, ids=ids, boxes=values)
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
