"""IFC -> knowledge graph benchmark: seconds, elements per second, triples and peak memory of
``campata.ifc2rdf.convert`` (bounding boxes and footprints included).

Models: the demo Volto Santo viaduct (9 spans), a large generated viaduct (the same generator
with many spans: ~20,000 elements, ~25 MB) and the largest readable files under the shared data
folder (``../shared/data/ifc``). Targets (issue 2): at least 5x faster than IFCtoLBD 2.49 at a
quarter of its memory, i.e. <= 4.5 s and 350 MB on web-ifc-buildings/Office_A_20110811.ifc
(IFCtoLBD: 22.8 s, 1.4 GB) and <= 18 s and 800 MB on a ~30 MB / ~20,000-element viaduct
(IFCtoLBD: 91-94 s, 3.2-3.8 GB).

Each conversion runs in a fresh child process (``python -m bench.ifc_to_graph --child``), timed
from the parent around the whole process (interpreter start included, as a command-line
converter is timed) and inside around ``convert`` alone. Peak memory is the largest resident
memory of the child and its descendants together (the geometry worker of large files), sampled
from /proc every 20 ms, and never less than the child's own exact high-water mark (VmHWM).
(``getrusage().ru_maxrss`` would be wrong: Linux carries it across fork and exec, so a child
would report at least the benchmark process's own size.)
The machine's load average is printed with the figures: other work on the two cores slows every
figure down.

Run: ``.venv/bin/python -m bench.ifc_to_graph [--spans 650] [--repeat 3] [--quick]``; prints the
figures and writes ``bench/out/ifc_to_graph.json``.
"""

from __future__ import annotations

import argparse
import json
import os
import platform as host
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
OUT = Path(__file__).resolve().parent / "out" / "ifc_to_graph.json"
SHARED_IFC = Path(os.environ.get("CAMPATA_SHARED_DATA", ROOT.parent / "shared" / "data")) / "ifc"
LARGEST_SHARED = 3

TARGETS = {
    "web-ifc-buildings/Office_A_20110811.ifc": {"seconds": 4.5, "peak_rss_mb": 350.0,
                                                "ifctolbd": "22.8 s, 1.4 GB"},
    "large generated viaduct": {"seconds": 18.0, "peak_rss_mb": 800.0, "ifctolbd": "91-94 s, 3.2-3.8 GB"},
}


def _status_kb(pid: int | str, field: str) -> int:
    try:
        with open(f"/proc/{pid}/status") as fh:
            for line in fh:
                if line.startswith(field + ":"):
                    return int(line.split()[1])
    except OSError:
        pass
    return 0


def _descendants(pid: int) -> list[int]:
    out, todo = [], [pid]
    while todo:
        p = todo.pop()
        try:
            with open(f"/proc/{p}/task/{p}/children") as fh:
                kids = [int(k) for k in fh.read().split()]
        except OSError:
            kids = []
        out.extend(kids)
        todo.extend(kids)
    return out


class _TreeRssSampler:
    """Samples the resident memory of this process and its descendants every 20 ms.

    ``ru_maxrss`` is no use here: Linux carries a process's high-water mark across fork and exec,
    so a child reports at least its parent's size. /proc VmRSS / VmHWM belong to the new address
    space and are exact for it.
    """

    def __init__(self) -> None:
        import threading

        self.peak_kb = 0
        self.peak_workers_kb = 0
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._run, daemon=True)
        self._thread.start()

    def _run(self) -> None:
        me = os.getpid()
        while not self._stop.wait(0.02):
            workers = sum(_status_kb(k, "VmRSS") for k in _descendants(me))
            self.peak_workers_kb = max(self.peak_workers_kb, workers)
            self.peak_kb = max(self.peak_kb, _status_kb(me, "VmRSS") + workers)

    def stop(self) -> None:
        self._stop.set()
        self._thread.join()


def _child(path: str, out_dir: str) -> None:
    """Convert one file and print one JSON line of figures (runs in the child process)."""
    from campata.ifc2rdf import convert

    sampler = _TreeRssSampler()
    stages: dict[str, float] = {}
    started = time.perf_counter()

    def progress(stage: str, _fraction: float) -> None:
        stages.setdefault(stage, round(time.perf_counter() - started, 3))

    conv = convert(Path(path), model_id="bench", out_dir=Path(out_dir), progress=progress)
    seconds = time.perf_counter() - started
    sampler.stop()
    self_kb = _status_kb("self", "VmHWM")
    print(json.dumps({
        "convert_s": seconds,
        "elements": conv.element_count,
        "boxes": len(conv.element_boxes),
        "triples": conv.triple_count,
        "ntriples_mb": conv.ntriples_path.stat().st_size / 1e6,
        "rss_self_mb": self_kb / 1024,
        "rss_geometry_worker_mb": sampler.peak_workers_kb / 1024,
        "rss_tree_peak_mb": max(sampler.peak_kb, self_kb) / 1024,
        "stage_start_s": stages,
        "georeferenced": conv.georef is not None,
    }))


def _measure(path: Path, repeat: int) -> dict:
    runs = []
    for _ in range(repeat):
        with tempfile.TemporaryDirectory(prefix="campata-bench-") as out:
            t0 = time.perf_counter()
            proc = subprocess.run(
                [sys.executable, "-m", "bench.ifc_to_graph", "--child", str(path), out],
                cwd=ROOT, capture_output=True, text=True,
            )
            wall = time.perf_counter() - t0
        if proc.returncode != 0:
            raise RuntimeError(f"conversion of {path} failed:\n{proc.stderr[-2000:]}")
        line = [ln for ln in proc.stdout.splitlines() if ln.startswith("{")][-1]
        run = json.loads(line)
        run["process_s"] = wall
        run["peak_rss_mb"] = run["rss_tree_peak_mb"]
        runs.append(run)
    best = min(runs, key=lambda r: r["process_s"])
    med_s = statistics.median(r["process_s"] for r in runs)
    return {
        "file_mb": path.stat().st_size / 1e6,
        "elements": best["elements"],
        "boxes": best["boxes"],
        "triples": best["triples"],
        "ntriples_mb": round(best["ntriples_mb"], 2),
        "seconds_median": round(med_s, 2),
        "seconds_min": round(best["process_s"], 2),
        "convert_s_median": round(statistics.median(r["convert_s"] for r in runs), 2),
        "elements_per_s": round(best["elements"] / med_s, 1),
        "triples_per_s": round(best["triples"] / med_s, 1),
        "peak_rss_mb_max": round(max(r["peak_rss_mb"] for r in runs), 1),
        "rss_self_mb_max": round(max(r["rss_self_mb"] for r in runs), 1),
        "rss_geometry_worker_mb_max": round(max(r["rss_geometry_worker_mb"] for r in runs), 1),
        "stage_start_s": best["stage_start_s"],
        "georeferenced": best["georeferenced"],
        "runs": len(runs),
    }


def _largest_shared(n: int) -> list[Path]:
    from campata.ifc.errors import IfcError
    from campata.ifc.reader import check_ifc_file

    if not SHARED_IFC.is_dir():
        print(f"shared data not found at {SHARED_IFC}: skipping the shared files", file=sys.stderr)
        return []
    readable = []
    for p in SHARED_IFC.rglob("*"):
        if p.suffix.lower() != ".ifc" or not p.is_file():
            continue
        try:
            check_ifc_file(p)
        except IfcError:
            continue
        readable.append(p)
    readable.sort(key=lambda p: p.stat().st_size, reverse=True)
    return readable[:n]


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--child", nargs=2, metavar=("IFC", "OUT_DIR"), help=argparse.SUPPRESS)
    parser.add_argument("--spans", type=int, default=650, help="spans of the large viaduct (default 650)")
    parser.add_argument("--repeat", type=int, default=3, help="runs per model (median reported)")
    parser.add_argument("--quick", action="store_true", help="one run each, 150-span large viaduct")
    args, _unknown = parser.parse_known_args()
    if args.child:
        _child(*args.child)
        return
    if args.quick:
        args.repeat, args.spans = 1, 150

    from campata.demo.viaduct import write_viaduct

    load = os.getloadavg()
    results = {}
    with tempfile.TemporaryDirectory(prefix="campata-bench-models-") as tmp:
        demo = write_viaduct(Path(tmp) / "volto-santo-demo.ifc")
        t0 = time.perf_counter()
        large = write_viaduct(Path(tmp) / f"volto-santo-{args.spans}-spans.ifc", spans=args.spans)
        generate_s = time.perf_counter() - t0
        cases = [("demo viaduct (9 spans)", demo), ("large generated viaduct", large)]
        for p in _largest_shared(LARGEST_SHARED):
            cases.append((str(p.relative_to(SHARED_IFC)), p))
        office = SHARED_IFC / "web-ifc-buildings/Office_A_20110811.ifc"
        if office.is_file() and all(p != office for _, p in cases):
            cases.append((str(office.relative_to(SHARED_IFC)), office))
        for name, path in cases:
            results[name] = _measure(path, args.repeat)
            results[name]["target"] = TARGETS.get(name)
            _print_row(name, results[name])
    report = {
        "benchmark": "ifc_to_graph",
        "host": {"machine": host.machine(), "cpus": os.cpu_count(), "python": host.python_version(),
                 "load_average_at_start": [round(v, 2) for v in load]},
        "large_viaduct": {"spans": args.spans, "generate_s": round(generate_s, 2)},
        "repeat": args.repeat,
        "results": results,
    }
    OUT.parent.mkdir(parents=True, exist_ok=True)
    OUT.write_text(json.dumps(report, indent=2) + "\n")
    print(f"\nload average at start {load[0]:.2f} on {os.cpu_count()} cores; "
          f"large viaduct: {args.spans} spans generated in {generate_s:.1f} s")
    print(f"wrote {OUT}")


def _print_row(name: str, r: dict) -> None:
    line = (f"{name:58s} {r['file_mb']:6.1f} MB {r['elements']:6d} el {r['triples']:8d} tr  "
            f"{r['seconds_median']:6.2f} s (min {r['seconds_min']:.2f}, convert {r['convert_s_median']:.2f})  "
            f"{r['elements_per_s']:8.0f} el/s  peak {r['peak_rss_mb_max']:6.0f} MB")
    target = r.get("target")
    if target:
        ok = r["seconds_median"] <= target["seconds"] and r["peak_rss_mb_max"] <= target["peak_rss_mb"]
        line += (f"  [target <= {target['seconds']} s, <= {target['peak_rss_mb']:.0f} MB: "
                 f"{'met' if ok else 'MISSED'}; IFCtoLBD {target['ifctolbd']}]")
    print(line, flush=True)


if __name__ == "__main__":
    main()
