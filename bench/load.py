"""Load benchmark: many uploaders and readers at once against ``campata serve`` on loopback.

A real server (embedded graph store, filesystem lake) holds the demo viaduct. For ``--duration``
seconds, ``--uploaders`` clients upload distinct 4-megapixel photos posed beside the viaduct (the
full ingest: validation, pose, web copy and thumbnail, placement, element links, lake, graph,
index), ``--readers`` clients read in turn the scenes list, the scene's photos, a thumbnail of an
acknowledged photo, the nearby models and a SPARQL query, and a few IFC files are uploaded and
parsed. All clients are coroutines of one asyncio loop in this process (its CPU time is printed:
it shares the two cores with the server).

Each reader is a viewer of its own and sends its next read as soon as the last is answered
(``--pause-s`` adds a pause between reads, as a person browsing would): back to back, the mean read
latency is the number of readers over the reads per second, whatever the server does per read.

Printed and written to ``bench/out/load.json``: throughput and p50/p95/p99 latency per route, the
server's resident memory (its process and its children) sampled every second, each read route's
server CPU time and latency when sent alone afterwards (``--alone-requests`` one at a time: the
cost of a read without queueing), and the check made afterwards: every acknowledged upload is
readable through the API and, once the server is stopped, ``fsck`` is clean and each photo is in
the graph once (one ``dcterms:dateSubmitted``).

Targets (issue 15): read p95 under load <= 200 ms; server memory flat after the first minute of a
10-minute run (``--duration 600``); ingest still >= 20 photos/s at 4 MP; nothing lost or duplicated.

Run: ``make bench-load`` or ``.venv/bin/python -m bench.load [--duration S] [--uploaders N]
[--readers N] [--ifc N] [--pause-s S] [--alone-requests N]``.
"""

from __future__ import annotations

import argparse
import asyncio
import json
import os
import random
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import httpx
import numpy as np

from bench.image_ingest import SIZE, _build_platform, _cpu_s, _free_port, _photos

ROOT = Path(__file__).resolve().parents[1]
OUT = ROOT / "bench" / "out" / "load.json"
HOUSE = "ifc/web-ifc-buildings/IfcOpenHouse_IFC4.ifc"
TARGET_READ_P95_MS = 200.0
TARGET_PHOTOS_PER_S = 20.0
DISTINCT_SOURCES = 60
"""Photos encoded once; every upload makes its own bytes from one by a unique capture time."""


def _rss_kib(pid: int) -> int:
    """Resident memory of a process and its descendants (proc(5): VmRSS)."""
    total, todo = 0, [pid]
    children: dict[int, list[int]] = {}
    for stat in Path("/proc").glob("[0-9]*/stat"):
        try:
            ppid = int(stat.read_text().rsplit(")", 1)[1].split()[1])
        except (OSError, ValueError, IndexError):
            continue
        children.setdefault(ppid, []).append(int(stat.parent.name))
    while todo:
        p = todo.pop()
        todo += children.get(p, [])
        try:
            for line in Path(f"/proc/{p}/status").read_text().splitlines():
                if line.startswith("VmRSS:"):
                    total += int(line.split()[1])
        except OSError:
            pass
    return total


def _unique(source: bytes, n: int) -> bytes:
    """The photo with its XMP capture time made unique (a new SHA-256, the same pixels)."""
    marker = b'campata:CaptureTime="2026-12-14T10:'
    at = source.index(marker) + len(marker)
    return source[:at] + f"{n // 60 % 60:02d}:{n % 60:02d}.{n // 3600 % 1000:03d}Z\"".encode() + \
        source[source.index(b'"', at) + 1:]


READ_ROUTES = ("scenes", "photos", "thumbnail", "nearby", "sparql")


def _timer(rec: "Recorder"):
    """A ``timed`` that records into ``rec`` (the reads-alone phase)."""

    async def time_it(client: httpx.AsyncClient, route: str, method: str, url: str, **kw):
        t0 = time.perf_counter()
        r = await client.request(method, url, **kw)
        rec.add(route, time.perf_counter() - t0, r.status_code, r.status_code < 300)
        return r

    return time_it


class Recorder:
    def __init__(self) -> None:
        self.latencies: dict[str, list[float]] = {}
        self.errors: dict[str, dict[int, int]] = {}

    def add(self, route: str, seconds: float, status: int, ok: bool) -> None:
        self.latencies.setdefault(route, []).append(seconds)
        if not ok:
            errors = self.errors.setdefault(route, {})
            errors[status] = errors.get(status, 0) + 1

    def table(self, wall_s: float) -> dict:
        out = {}
        for route, values in sorted(self.latencies.items()):
            a = 1000 * np.array(values)
            out[route] = {"requests": len(values), "per_s": len(values) / wall_s,
                          "p50_ms": float(np.percentile(a, 50)), "p95_ms": float(np.percentile(a, 95)),
                          "p99_ms": float(np.percentile(a, 99)), "errors": self.errors.get(route, {})}
        return out


async def _run(base: str, tokens: dict[str, str], scene_id: str, photos: list[bytes], ifc: bytes, args,
               server_pid: int) -> dict:
    rec = Recorder()
    acknowledged: dict[str, int] = {}
    memory: list[tuple[float, int]] = []
    stop = asyncio.Event()
    counter = iter(range(10**9))
    limits = httpx.Limits(max_connections=args.uploaders + args.readers + 8)

    async def timed(client: httpx.AsyncClient, route: str, method: str, url: str, **kw) -> httpx.Response | None:
        t0 = time.perf_counter()
        try:
            r = await client.request(method, url, **kw)
        except httpx.HTTPError:
            rec.add(route, time.perf_counter() - t0, 0, False)
            return None
        rec.add(route, time.perf_counter() - t0, r.status_code, r.status_code < 300)
        return r

    async def uploader(client: httpx.AsyncClient) -> None:
        while not stop.is_set():
            n = next(counter)
            body = _unique(photos[n % len(photos)], n)
            r = await timed(client, "POST /api/images", "POST", "/api/images",
                            files={"file": (f"p{n}.jpg", body, "image/jpeg")},
                            headers={"Authorization": f"Bearer {tokens['inspector']}"})
            if r is not None and r.status_code == 201:
                sha = r.json()["id"]
                acknowledged[sha] = acknowledged.get(sha, 0) + 1

    def read_once(client: httpx.AsyncClient, route: str, headers: dict, rng: random.Random, time_it=None):
        """One read of ``route`` (None when there is nothing to read yet)."""
        time_it = time_it or timed
        if route == "scenes":
            return time_it(client, "GET /api/scenes", "GET", "/api/scenes", headers=headers)
        if route == "photos":
            return time_it(client, "GET /api/images?scene_id", "GET", "/api/images",
                           params={"scene_id": scene_id, "limit": 50}, headers=headers)
        if route == "thumbnail":
            if not acknowledged:
                return None
            sha = rng.choice(list(acknowledged))
            return time_it(client, "GET /api/images/{id}/file/thumbnail", "GET", f"/api/images/{sha}/file/thumbnail",
                           headers=headers)
        if route == "nearby":
            return time_it(client, "GET /api/models/nearby", "GET", "/api/models/nearby",
                           params={"lat": 40.8700, "lon": 14.2400, "radius_m": 500}, headers=headers)
        return time_it(client, "POST /sparql", "POST", "/sparql", headers=headers, data={
            "query": "SELECT ?img ?t WHERE { GRAPH ?g { ?img <http://purl.org/dc/terms/dateSubmitted> ?t } }"
                     " ORDER BY DESC(?t) LIMIT 20"})

    async def reader(client: httpx.AsyncClient, k: int) -> None:
        # each reader is a person of their own: /sparql bounds the queries one user runs at once
        headers = {"Authorization": f"Bearer {tokens['viewers'][k % len(tokens['viewers'])]}"}
        rng = random.Random(k)
        i = k
        while not stop.is_set():
            read = read_once(client, READ_ROUTES[i % len(READ_ROUTES)], headers, rng)
            i += 1
            if read is not None:
                await read
            if args.pause_s > 0:
                await asyncio.sleep(args.pause_s)

    async def ifc_uploads(client: httpx.AsyncClient) -> None:
        headers = {"Authorization": f"Bearer {tokens['manager']}"}
        for n in range(args.ifc):
            await asyncio.sleep(args.duration / (args.ifc + 1))
            if stop.is_set():
                return
            body = ifc.replace(b"FILE_NAME('", f"FILE_NAME('load-{n}-".encode(), 1)
            await timed(client, "POST /api/scenes/{id}/models", "POST", f"/api/scenes/{scene_id}/models",
                        files={"file": (f"house-{n}.ifc", body, "application/x-step")}, headers=headers)

    async def sampler() -> None:
        t0 = time.monotonic()
        while not stop.is_set():
            memory.append((time.monotonic() - t0, _rss_kib(server_pid)))
            await asyncio.sleep(1.0)

    cpu0, client0 = _cpu_s(server_pid), time.process_time()
    started = time.perf_counter()
    async with httpx.AsyncClient(base_url=base, timeout=120, limits=limits) as client:
        tasks = [asyncio.create_task(uploader(client)) for _ in range(args.uploaders)]
        tasks += [asyncio.create_task(reader(client, k)) for k in range(args.readers)]
        tasks += [asyncio.create_task(ifc_uploads(client)), asyncio.create_task(sampler())]
        await asyncio.sleep(args.duration)
        stop.set()
        await asyncio.gather(*tasks)
        wall = time.perf_counter() - started
        # every acknowledged upload is readable through the API
        missing = 0
        for sha in acknowledged:
            r = await client.get(f"/api/images/{sha}", headers={"Authorization": f"Bearer {tokens['viewers'][0]}"})
            missing += r.status_code != 200
        # the same reads alone, one at a time: what each costs the server without queueing behind others
        alone: dict[str, dict] = {}
        headers = {"Authorization": f"Bearer {tokens['viewers'][0]}"}
        for route in READ_ROUTES:
            quiet = Recorder()
            cpu_before = _cpu_s(server_pid)
            for _ in range(args.alone_requests):
                read = read_once(client, route, headers, random.Random(1), time_it=_timer(quiet))
                await read
            (name, values), = quiet.latencies.items()
            alone[name] = {"server_cpu_ms": 1000 * (_cpu_s(server_pid) - cpu_before) / len(values),
                           "p50_ms": float(np.percentile(1000 * np.array(values), 50))}
    return {"wall_s": wall, "routes": rec.table(wall), "reads_alone": alone, "acknowledged": len(acknowledged),
            "acknowledged_twice": sum(1 for v in acknowledged.values() if v > 1), "missing_through_api": missing,
            "memory_kib": memory, "server_cpu_s": _cpu_s(server_pid) - cpu0,
            "client_cpu_s": time.process_time() - client0, "acknowledged_hashes": sorted(acknowledged)}


def _verify_stores(data_dir: Path, acknowledged: list[str]) -> dict:
    from campata.config import Settings
    from campata.platform import open_platform
    from campata.services import fsck
    from campata.services.images import image_store

    p = open_platform(Settings(data_dir=data_dir), start_jobs=False, recover=False, upgrade_graphs=False)
    try:
        report = fsck.check(p)
        indexed = image_store(p).known_hashes()
        rows = p.graph.select("SELECT ?sha (COUNT(?d) AS ?n) WHERE { GRAPH ?g { ?i <https://w3id.org/campata/ns#sha256>"
                              " ?sha ; <http://purl.org/dc/terms/dateSubmitted> ?d } } GROUP BY ?sha")
        submitted = {str(r["sha"]): int(r["n"]) for r in rows}
    finally:
        p.close()
    return {"fsck_problems": sorted({pr.kind for pr in report.problems}),
            "acknowledged_not_indexed": len(set(acknowledged) - indexed),
            "acknowledged_not_once_in_graph": sum(1 for s in acknowledged if submitted.get(s) != 1)}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--duration", type=float, default=60.0)
    parser.add_argument("--uploaders", type=int, default=30)
    parser.add_argument("--readers", type=int, default=30)
    parser.add_argument("--ifc", type=int, default=3)
    parser.add_argument("--pause-s", type=float, default=0.0,
                        help="each reader's pause between two reads (0: back to back, the heaviest load)")
    parser.add_argument("--alone-requests", type=int, default=20,
                        help="requests per read route afterwards, one at a time, for each route's own cost")
    args, _ = parser.parse_known_args()
    shared = Path(os.environ.get("CAMPATA_SHARED_DATA", ROOT.parent / "shared" / "data"))
    ifc = (shared / HOUSE).read_bytes()
    with tempfile.TemporaryDirectory() as tmp:
        data_dir = Path(tmp) / "data"
        print("loading the demo viaduct and preparing photos ...", flush=True)
        georef, inspector = _build_platform(data_dir)
        from campata.auth.roles import Role
        from campata.auth.testing import create_user_with_token
        from campata.config import Settings
        from campata.index import open_index

        settings = Settings(data_dir=data_dir)
        viewers = [create_user_with_token(settings, f"reader{k}", Role.VIEWER)[1] for k in range(args.readers)]
        _, manager = create_user_with_token(settings, "office", Role.MANAGER)
        index = open_index(settings.index_path)
        scene_id = index.list_scenes()[0].id
        index.close()
        photos, origin = _photos(DISTINCT_SOURCES, georef)
        port = _free_port()
        env = {**os.environ, "CAMPATA_DATA_DIR": str(data_dir), "CAMPATA_MODE": "local"}
        server = subprocess.Popen(
            [sys.executable, "-c", "from campata.cli import app; app()", "serve", "--host", "127.0.0.1",
             "--port", str(port)], env=env, cwd=tmp, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
        base = f"http://127.0.0.1:{port}"
        try:
            deadline = time.monotonic() + 60
            while True:
                try:
                    if httpx.get(f"{base}/api/health", timeout=2).status_code == 200:
                        break
                except httpx.HTTPError:
                    pass
                if time.monotonic() > deadline or server.poll() is not None:
                    raise RuntimeError("the server did not start")
                time.sleep(0.2)
            load_before = os.getloadavg()[0]
            tokens = {"inspector": inspector, "viewers": viewers, "manager": manager}
            print(f"running {args.uploaders} uploaders, {args.readers} readers and {args.ifc} IFC uploads for"
                  f" {args.duration:g} s ...", flush=True)
            result = asyncio.run(_run(base, tokens, scene_id, photos, ifc, args, server.pid))
        finally:
            server.terminate()
            try:
                server.wait(timeout=30)
            except subprocess.TimeoutExpired:
                server.kill()
        result["stores"] = _verify_stores(data_dir, result.pop("acknowledged_hashes"))
    _report(result, args, origin, load_before)


def _report(result: dict, args, origin: str, load_before: float) -> None:
    routes = result["routes"]
    reads = [r for name, r in routes.items() if name.startswith("GET") or name == "POST /sparql"]
    worst_read_p95 = max((r["p95_ms"] for r in reads), default=float("nan"))
    uploads = routes.get("POST /api/images", {"per_s": 0.0})
    memory = result["memory_kib"]
    after_minute = [kib for t, kib in memory if t >= 60.0]
    summary = {
        "benchmark": "load", "duration_s": args.duration, "uploaders": args.uploaders, "readers": args.readers,
        "reader_pause_s": args.pause_s,
        "ifc_uploads": args.ifc, "photo_size_px": list(SIZE), "photo_source": origin,
        "photos_acknowledged_per_s": result["acknowledged"] / result["wall_s"],
        "worst_read_p95_ms": worst_read_p95, "target_read_p95_ms": TARGET_READ_P95_MS,
        "target_photos_per_s": TARGET_PHOTOS_PER_S,
        "server_rss_mib_start": memory[0][1] / 1024 if memory else None,
        "server_rss_mib_max": max(k for _, k in memory) / 1024 if memory else None,
        "server_rss_mib_end": memory[-1][1] / 1024 if memory else None,
        "server_rss_growth_after_first_minute_mib": (after_minute[-1] - after_minute[0]) / 1024 if len(after_minute) > 1
        else None,
        "server_cores_busy": result["server_cpu_s"] / result["wall_s"],
        "client_cores_busy": result["client_cpu_s"] / result["wall_s"],
        "machine": {"cpu_count": os.cpu_count(), "load_avg_1m_before": load_before, "load_avg_1m": os.getloadavg()[0]},
        **{k: v for k, v in result.items() if k not in ("memory_kib", "server_cpu_s", "client_cpu_s")},
        "memory_kib": memory,
    }
    OUT.parent.mkdir(parents=True, exist_ok=True)
    OUT.write_text(json.dumps(summary, indent=2) + "\n")
    print(f"load: {args.uploaders} uploaders, {args.readers} readers, {args.ifc} IFC uploads, {result['wall_s']:.0f} s,"
          f" photos {SIZE[0]} x {SIZE[1]} ({origin})")
    print(f"  {'route':<38} {'req':>6} {'req/s':>7} {'p50 ms':>8} {'p95 ms':>8} {'p99 ms':>8}  errors")
    for name, r in routes.items():
        print(f"  {name:<38} {r['requests']:>6} {r['per_s']:>7.1f} {r['p50_ms']:>8.0f} {r['p95_ms']:>8.0f}"
              f" {r['p99_ms']:>8.0f}  {r['errors'] or ''}")
    print(f"  photos acknowledged {result['acknowledged']} ({summary['photos_acknowledged_per_s']:.1f}/s; target >="
          f" {TARGET_PHOTOS_PER_S:g}/s: {'met' if summary['photos_acknowledged_per_s'] >= TARGET_PHOTOS_PER_S else 'NOT met'})")
    print(f"  worst read p95 {worst_read_p95:.0f} ms (target <= {TARGET_READ_P95_MS:g} ms:"
          f" {'met' if worst_read_p95 <= TARGET_READ_P95_MS else 'NOT met'})")
    reads_per_s = sum(r["per_s"] for r in reads)
    if reads_per_s > 0 and args.pause_s == 0:
        # Little's law for readers that send their next read as soon as the last is answered
        print(f"  {args.readers} readers back to back at {reads_per_s:.0f} reads/s: a mean read latency of"
              f" {1000 * args.readers / reads_per_s:.0f} ms follows from the throughput alone (readers / reads per s)")
    print(f"  reads alone afterwards, one at a time ({args.alone_requests} each): "
          + ", ".join(f"{name.split(' ', 1)[1]} {r['server_cpu_ms']:.1f} ms server CPU / {r['p50_ms']:.0f} ms p50"
                      for name, r in result["reads_alone"].items()))
    if memory:
        marks = [f"{t:.0f}s {k / 1024:.0f}" for t, k in memory[:: max(1, len(memory) // 10)]]
        print(f"  server memory (MiB, process and children): {', '.join(marks)}; max {summary['server_rss_mib_max']:.0f}")
        growth = summary["server_rss_growth_after_first_minute_mib"]
        print("  memory growth after the first minute: "
              + (f"{growth:+.0f} MiB" if growth is not None else "run longer than 60 s to see it (--duration 600)"))
    stores = result["stores"]
    print(f"  afterwards: missing through the API {result['missing_through_api']}, acknowledged twice"
          f" {result['acknowledged_twice']}, not indexed {stores['acknowledged_not_indexed']}, not once in the graph"
          f" {stores['acknowledged_not_once_in_graph']}, fsck {stores['fsck_problems'] or 'clean'}")
    print(f"  server {summary['server_cores_busy']:.2f} cores busy, this client {summary['client_cores_busy']:.2f};"
          f" load average before {load_before:.2f}, at the end {summary['machine']['load_avg_1m']:.2f}")
    print(f"  written to {OUT}")


if __name__ == "__main__":
    main()
