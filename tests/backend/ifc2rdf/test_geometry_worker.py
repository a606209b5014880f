"""The geometry child process: same boxes as in process, no process left behind when the
conversion is killed, and a kernel failure becomes a warning, not a crash."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from campata.demo.viaduct import write_viaduct
from campata.ifc2rdf import convert


def _workers_for(path: Path) -> list[int]:
    pids = []
    for entry in Path("/proc").iterdir():
        if not entry.name.isdigit():
            continue
        try:
            cmdline = (entry / "cmdline").read_bytes().split(b"\0")
        except OSError:
            continue
        if b"campata.ifc2rdf.boxes_worker" in cmdline and str(path).encode() in cmdline:
            pids.append(int(entry.name))
    return pids


@pytest.mark.skipif(not Path("/proc").is_dir(), reason="needs Linux /proc")
def test_killing_the_conversion_kills_its_geometry_worker(tmp_path):
    model = write_viaduct(tmp_path / "viaduct.ifc", spans=120)
    script = (
        "import sys; from pathlib import Path; from campata.ifc2rdf import convert; "
        f"convert(Path({str(model)!r}), model_id='k', out_dir=Path({str(tmp_path / 'out')!r}), "
        "geometry_process=True)"
    )
    parent = subprocess.Popen([sys.executable, "-c", script])
    deadline = time.monotonic() + 60
    while not _workers_for(model):
        assert time.monotonic() < deadline, "the geometry worker never started"
        assert parent.poll() is None, "the conversion ended before its worker was seen"
        time.sleep(0.05)
    os.kill(parent.pid, signal.SIGKILL)
    parent.wait()
    deadline = time.monotonic() + 10
    while _workers_for(model):
        assert time.monotonic() < deadline, "the geometry worker outlived the killed conversion"
        time.sleep(0.05)


def test_a_failing_geometry_worker_becomes_a_warning(ifc_dir, tmp_path, monkeypatch):
    """A real worker that fails (here: it is sent to read a file that does not exist) costs the
    boxes, with a warning naming the failure; the graph is still written."""
    import importlib

    from campata.ifc2rdf import geometry

    module = importlib.import_module("campata.ifc2rdf.convert")
    missing = tmp_path / "missing.ifc"

    class MisdirectedJob(geometry.BoxesJob):
        def __init__(self, path: str, threads: int | None = None):
            super().__init__(str(missing), threads)

    monkeypatch.setattr(module, "BoxesJob", MisdirectedJob)
    conv = convert(ifc_dir / "web-ifc-buildings/duplex.ifc", model_id="w", out_dir=tmp_path / "out",
                   geometry_process=True)
    assert conv.element_boxes == [] and conv.element_count > 0
    assert any("geometry kernel failed" in w for w in conv.warnings)
    assert conv.ntriples_path.exists()
