"""Nearby-models benchmark: proximity queries against 100,000 models registered in the index.

Target (issue 2): p95 under 5 ms per query in process, with 100,000 models. The models are
placed as the platform would see them: half clustered around 250 "cities" (Gaussian, sigma 3 km,
so a 200 m query there finds a few neighbours), half spread uniformly over the sphere, each with
an extent of 20-400 m. Queries are drawn near cluster centres (busy areas) and uniformly
(empty areas), plus a set on the antimeridian and at high latitude. Each query is timed with
``time.perf_counter`` around ``Index.models_near`` (R*Tree candidates + exact geodesic distances),
at the paper's S_max of 200 m and at 2 km (more candidates per query).

Run: ``.venv/bin/python -m bench.nearby [--models N] [--queries Q] [--radius M ...]``; prints the
figures and writes
``bench/out/nearby.json``.
"""

from __future__ import annotations

import argparse
import json
import math
import platform as host
import random
import statistics
import tempfile
import time
from pathlib import Path

import numpy as np

from campata.index import Extent, Index, ModelRecord, SceneRecord, utc_now

OUT = Path(__file__).resolve().parent / "out" / "nearby.json"
TARGET_P95_MS = 5.0
M_PER_DEG_LAT = 111_320.0


def _offset(lat: float, lon: float, north_m: float, east_m: float) -> tuple[float, float]:
    lat2 = lat + north_m / M_PER_DEG_LAT
    lat2 = max(-89.9999, min(89.9999, lat2))
    lon2 = lon + east_m / (M_PER_DEG_LAT * max(0.01, math.cos(math.radians(lat2))))
    return lat2, (lon2 + 180.0) % 360.0 - 180.0


def _uniform_sphere(rng: random.Random) -> tuple[float, float]:
    return math.degrees(math.asin(rng.uniform(-1.0, 1.0))), rng.uniform(-180.0, 180.0)


def build(index: Index, n_models: int, rng: random.Random) -> list[tuple[float, float]]:
    index.insert_scene(SceneRecord(id="bench", name="bench", description="", created_at=utc_now()))
    cities = [_uniform_sphere(rng) for _ in range(250)]
    now = utc_now()

    def models():
        for i in range(n_models):
            if i % 2 == 0:
                c = cities[rng.randrange(len(cities))]
                lat, lon = _offset(c[0], c[1], rng.gauss(0, 3000), rng.gauss(0, 3000))
            else:
                lat, lon = _uniform_sphere(rng)
            w, h = rng.uniform(20, 400), rng.uniform(20, 400)
            lat2, lon2 = _offset(lat, lon, h, w)
            extent = Extent(lat, lon, max(lat, lat2), lon2)
            yield ModelRecord(
                id=f"m{i:06d}", scene_id="bench", name=f"model {i}", filename=f"m{i}.ifc",
                sha256=f"{i:064x}", size_bytes=1, source_key=f"ifc/{i}", status="ready",
                created_at=now, updated_at=now, extent=extent,
            )

    index.put_models(models())
    return cities


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--models", type=int, default=100_000)
    parser.add_argument("--queries", type=int, default=3000)
    parser.add_argument("--radius", type=float, action="append",
                        help="search radius in metres (repeatable; default 200, the paper's S_max, and 2000)")
    args, _ = parser.parse_known_args()
    rng = random.Random(42)
    with tempfile.TemporaryDirectory() as tmp:
        index = Index(Path(tmp) / "index.sqlite")
        t0 = time.perf_counter()
        cities = build(index, args.models, rng)
        build_s = time.perf_counter() - t0
        points = []
        for i in range(args.queries):
            kind = i % 4
            if kind in (0, 1):
                c = cities[rng.randrange(len(cities))]
                points.append(("busy", *_offset(c[0], c[1], rng.gauss(0, 2000), rng.gauss(0, 2000))))
            elif kind == 2:
                points.append(("uniform", *_uniform_sphere(rng)))
            else:
                edge = rng.choice([(rng.uniform(-60, 60), rng.choice([179.9995, -179.9995])),
                                   (rng.choice([89.9995, -89.9995, 85.0, -85.0]), rng.uniform(-180, 180))])
                points.append(("antimeridian/polar", *edge))
        radii = args.radius or [200.0, 2000.0]
        for _, lat, lon in points[:200]:  # warm the page cache and the connection
            index.models_near(lat, lon, radii[0])
        results = {}
        for radius in radii:
            times_ms: dict[str, list[float]] = {}
            hits: dict[str, list[int]] = {}
            for kind, lat, lon in points:
                t = time.perf_counter()
                found = index.models_near(lat, lon, radius)
                dt = (time.perf_counter() - t) * 1000.0
                for key in (kind, "all"):
                    times_ms.setdefault(key, []).append(dt)
                    hits.setdefault(key, []).append(len(found))
            rows = {}
            for kind in ("all", "busy", "uniform", "antimeridian/polar"):
                ts = times_ms[kind]
                rows[kind] = {
                    "queries": len(ts), "p50_ms": round(float(np.percentile(ts, 50)), 3),
                    "p95_ms": round(float(np.percentile(ts, 95)), 3), "p99_ms": round(float(np.percentile(ts, 99)), 3),
                    "max_ms": round(max(ts), 3), "mean_hits": round(statistics.fmean(hits[kind]), 2),
                    "max_hits": max(hits[kind]),
                }
            results[f"{radius:g}"] = rows
        index.close()
    result = {
        "benchmark": "nearby", "models": args.models, "index_build_s": round(build_s, 2),
        "target_p95_ms": TARGET_P95_MS, "results_by_radius_m": results, "python": host.python_version(),
        "machine": host.machine(), "measured_at": utc_now(),
    }
    print(f"nearby models: {args.models} models in the index (built in {build_s:.1f} s)")
    for radius, rows in results.items():
        print(f"radius {radius} m")
        print(f"{'queries':>20} {'n':>6} {'p50 ms':>8} {'p95 ms':>8} {'p99 ms':>8} {'max ms':>8} {'hits':>6}")
        for kind, r in rows.items():
            print(f"{kind:>20} {r['queries']:>6} {r['p50_ms']:>8.3f} {r['p95_ms']:>8.3f} {r['p99_ms']:>8.3f} "
                  f"{r['max_ms']:>8.3f} {r['mean_hits']:>6.2f}")
        verdict = "meets" if rows["all"]["p95_ms"] < TARGET_P95_MS else "misses"
        print(f"p95 {rows['all']['p95_ms']:.3f} ms {verdict} the target of {TARGET_P95_MS} ms")
    OUT.parent.mkdir(parents=True, exist_ok=True)
    OUT.write_text(json.dumps(result, indent=2))
    print(f"wrote {OUT}")


if __name__ == "__main__":
    main()
