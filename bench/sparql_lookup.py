"""Element lookup by IFC GlobalId through ``/sparql``, in a store of one million triples.

Target (issue 2): p95 under 20 ms per lookup.

The store holds an element-like graph shaped as the IFC-to-RDF converter writes it: 40 models,
one named graph each, 2,500 elements per model, 10 triples per element (ifcOWL class and
``bot:Element``, ``rdfs:label``, ``campata:globalId``, containment in a storey, a quantity value
node with its unit, a material, a CRS84 WKT footprint), loaded through
:meth:`GraphStore.replace_graph` (pyoxigraph's bulk loader for the embedded store). GlobalIds are
random 22-character strings over the IFC base-64 alphabet.

Each lookup is the query a client sends to find an element and its model::

    SELECT ?element ?model ?label ?class WHERE { GRAPH ?model {
      ?element campata:globalId "<GlobalId>" ; rdfs:label ?label ; a ?class .
      FILTER(?class != bot:Element) } }

sent as ``GET /sparql?query=...`` with a viewer's bearer token and ``Accept:
application/sparql-results+json``, and timed from the request to the last byte of the answer,
which is parsed and checked (one row, the right label). Two paths are measured:

- ``loopback``: the platform app (``create_app`` with only the sparql service) served by uvicorn on
  127.0.0.1, requests from ``httpx.Client`` in the same process (HTTP/1.1 keep-alive);
- ``in-process``: the same app called through ``httpx.ASGITransport`` (no sockets);
- ``store-only`` (for reference, not the target): the store's ``query()`` alone, as the endpoint
  calls it, without HTTP or token check.

Run: ``.venv/bin/python -m bench.sparql_lookup [--lookups N] [--store embedded|remote]``; prints the
figures and writes ``bench/out/sparql_lookup.json``. ``--store remote`` serves the graph from an
``oxigraph serve`` started on loopback (the ``oxigraph`` binary beside the interpreter or
$CAMPATA_OXIGRAPH_BIN) instead of the embedded pyoxigraph store.
"""

from __future__ import annotations

import argparse
import asyncio
import io
import json
import os
import platform as host
import random
import shutil
import socket
import statistics
import subprocess
import sys
import tempfile
import threading
import time
from pathlib import Path
from urllib.parse import quote

import httpx
import numpy as np
import uvicorn

from campata import vocab
from campata.auth import Role
from campata.auth.testing import bearer, create_user_with_token
from campata.config import Settings
from campata.main import create_app
from campata.stores.graph.base import RdfFormat, ResultFormat

OUT = Path(__file__).resolve().parent / "out" / "sparql_lookup.json"
TARGET_P95_MS = 20.0
MODELS = 40
ELEMENTS_PER_MODEL = 2_500
TRIPLES_PER_ELEMENT = 10
IFC_BASE64 = "0123456789ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz_$"
IFC_CLASSES = ["IfcPier", "IfcBeam", "IfcSlab", "IfcBearing", "IfcFooting", "IfcWall", "IfcColumn", "IfcMember"]
IFCOWL = "https://standards.buildingsmart.org/IFC/DEV/IFC4_3/OWL#"

LOOKUP = (
    f"PREFIX campata: <{vocab.CAMPATA}> PREFIX rdfs: <{vocab.RDFS}> PREFIX bot: <{vocab.BOT}>\n"
    "SELECT ?element ?model ?label ?class WHERE {{ GRAPH ?model {{\n"
    '  ?element campata:globalId "{global_id}" ; rdfs:label ?label ; a ?class .\n'
    "  FILTER(?class != bot:Element) }} }}"
)


def _global_id(rng: random.Random) -> str:
    return "".join(rng.choice(IFC_BASE64) for _ in range(22))


def model_ntriples(model_id: str, rng: random.Random, labels: dict[str, str]) -> bytes:
    """One model's graph as N-Triples, ELEMENTS_PER_MODEL elements of TRIPLES_PER_ELEMENT triples;
    records each element's GlobalId -> label in ``labels``."""
    model = vocab.model_iri(model_id)
    storey = f"<{model}:storey:deck>"
    lines = []
    for i in range(ELEMENTS_PER_MODEL):
        global_id = _global_id(rng)
        element = f"<{vocab.element_iri(model_id, global_id)}>"
        value = f"<{model}:quantity:{global_id}:Length>"
        cls = IFC_CLASSES[i % len(IFC_CLASSES)]
        labels[global_id] = f"{cls[3:]} {i}"
        x, y = 14.25741 + rng.uniform(-0.003, 0.003), 40.86919 + rng.uniform(-0.003, 0.003)
        lines += [
            f"{element} <{vocab.RDF}type> <{IFCOWL}{cls}> .",
            f"{element} <{vocab.RDF}type> <{vocab.BOT}Element> .",
            f'{element} <{vocab.RDFS}label> "{labels[global_id]}" .',
            f'{element} <{vocab.CAMPATA}globalId> "{global_id}" .',
            f"{storey} <{vocab.BOT}containsElement> {element} .",
            f"{element} <{vocab.PROPS}length> {value} .",
            f'{value} <http://schema.org/value> "{rng.uniform(0.5, 40):.3f}"^^<{vocab.XSD}decimal> .',
            f"{value} <{vocab.QUDT}unit> <{vocab.QUDT_UNIT}M> .",
            f'{element} <{vocab.PROPS}material> "Concrete C35/45" .',
            f'{element} <{vocab.GEO}asWKT> "POINT({x:.7f} {y:.7f})"^^<{vocab.GEO}wktLiteral> .',
        ]
    return ("\n".join(lines) + "\n").encode()


def _free_port() -> int:
    with socket.socket() as probe:
        probe.bind(("127.0.0.1", 0))
        return probe.getsockname()[1]


def _summary(samples_ms: list[float]) -> dict[str, float]:
    ordered = sorted(samples_ms)
    return {
        "n": len(ordered),
        "mean_ms": statistics.fmean(ordered),
        "p50_ms": float(np.percentile(ordered, 50)),
        "p95_ms": float(np.percentile(ordered, 95)),
        "p99_ms": float(np.percentile(ordered, 99)),
        "max_ms": ordered[-1],
    }


def _check(body: bytes, global_id: str, expected_label: str) -> None:
    (row,) = json.loads(body)["results"]["bindings"]
    if row["label"]["value"] != expected_label or not row["element"]["value"].endswith(quote(global_id, safe="_$-.")):
        raise AssertionError(f"wrong answer for {global_id}: {row}")


def _start_oxigraph(location: Path) -> tuple[subprocess.Popen, int]:
    binary = os.environ.get("CAMPATA_OXIGRAPH_BIN") or str(Path(sys.executable).with_name("oxigraph"))
    if not Path(binary).is_file():
        binary = shutil.which("oxigraph") or binary
    port = _free_port()
    process = subprocess.Popen(
        [binary, "serve", "--location", str(location), "--bind", f"127.0.0.1:{port}", "--union-default-graph"],
        stdout=subprocess.DEVNULL,
        stderr=subprocess.DEVNULL,
    )
    deadline = time.monotonic() + 30
    while True:
        try:
            httpx.get(f"http://127.0.0.1:{port}/query", params={"query": "ASK {}"}, timeout=1).raise_for_status()
            return process, port
        except httpx.HTTPError:
            if process.poll() is not None or time.monotonic() > deadline:
                raise RuntimeError("oxigraph serve did not start") from None
            time.sleep(0.1)


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--lookups", type=int, default=1000, help="timed lookups per path")
    parser.add_argument("--warmup", type=int, default=50)
    parser.add_argument("--store", choices=["embedded", "remote"], default="embedded")
    parser.add_argument("--seed", type=int, default=20240601)
    args = parser.parse_args(argv)
    rng = random.Random(args.seed)

    with tempfile.TemporaryDirectory(prefix="campata-bench-sparql-") as tmp:
        data_dir = Path(tmp) / "data"
        env: dict[str, str] = {}
        oxigraph = None
        if args.store == "remote":
            oxigraph, port = _start_oxigraph(Path(tmp) / "oxigraph")
            base = f"http://127.0.0.1:{port}"
            env = {"graph": "sparql", "graph_query_url": f"{base}/query",
                   "graph_update_url": f"{base}/update", "graph_store_url": f"{base}/store"}  # fmt: skip
        settings = Settings(_env_file=None, data_dir=data_dir, services="sparql", secret_key="bench-secret", **env)
        try:
            return _run(args, rng, settings)
        finally:
            if oxigraph is not None:
                oxigraph.terminate()
                oxigraph.wait(timeout=30)


def _run(args: argparse.Namespace, rng: random.Random, settings: Settings) -> int:
    from campata.stores.graph import open_graph_store

    labels: dict[str, str] = {}
    print(f"building {MODELS} models x {ELEMENTS_PER_MODEL} elements x {TRIPLES_PER_ELEMENT} triples "
          f"({args.store} store)...", flush=True)  # fmt: skip
    started = time.perf_counter()
    settings.data_dir.mkdir(parents=True, exist_ok=True)
    store = open_graph_store(settings)
    try:
        for m in range(MODELS):
            model_id = f"bench{m:03d}"
            store.replace_graph(vocab.model_iri(model_id), io.BytesIO(model_ntriples(model_id, rng, labels)),
                                RdfFormat.NTRIPLES)  # fmt: skip
        triples = store.triple_count()
    finally:
        store.close()
    load_s = time.perf_counter() - started
    global_ids = list(labels)
    print(f"loaded {triples:,} triples in {len(global_ids):,} elements in {load_s:.1f} s", flush=True)

    _, token = create_user_with_token(settings, "bench-viewer", Role.VIEWER)
    headers = {**bearer(token), "Accept": "application/sparql-results+json"}
    picks = [rng.choice(global_ids) for _ in range(args.warmup + args.lookups)]

    app = create_app(settings)
    port = _free_port()
    server = uvicorn.Server(uvicorn.Config(app, host="127.0.0.1", port=port, log_level="warning"))
    thread = threading.Thread(target=server.run, daemon=True)
    thread.start()
    while not server.started:
        if not thread.is_alive():
            raise RuntimeError("uvicorn did not start")
        time.sleep(0.05)
    results: dict[str, dict] = {}
    try:
        url = f"http://127.0.0.1:{port}/sparql"
        samples: list[float] = []
        with httpx.Client(headers=headers, timeout=30) as client:
            for n, gid in enumerate(picks):
                t0 = time.perf_counter()
                answer = client.get(url, params={"query": LOOKUP.format(global_id=gid)})
                body = answer.content
                elapsed_ms = (time.perf_counter() - t0) * 1000
                answer.raise_for_status()
                _check(body, gid, labels[gid])
                if n >= args.warmup:
                    samples.append(elapsed_ms)
        results["loopback"] = _summary(samples)

        async def in_process() -> list[float]:
            # The lifespan already ran under uvicorn; the ASGI app shares its platform.
            transport = httpx.ASGITransport(app=app)
            timed: list[float] = []
            async with httpx.AsyncClient(transport=transport, base_url="http://bench", headers=headers) as client:
                for n, gid in enumerate(picks):
                    t0 = time.perf_counter()
                    answer = await client.get("/sparql", params={"query": LOOKUP.format(global_id=gid)})
                    body = answer.content
                    elapsed_ms = (time.perf_counter() - t0) * 1000
                    answer.raise_for_status()
                    _check(body, gid, labels[gid])
                    if n >= args.warmup:
                        timed.append(elapsed_ms)
            return timed

        results["in-process"] = _summary(asyncio.run(in_process()))

        # For reference: the store's query() alone, as the endpoint calls it (no HTTP, no auth).
        graph = app.state.platform.graph
        timed = []
        for n, gid in enumerate(picks):
            t0 = time.perf_counter()
            result = graph.query(LOOKUP.format(global_id=gid), ResultFormat.JSON,
                                 timeout_s=settings.sparql_timeout_s, limit=settings.sparql_result_limit)  # fmt: skip
            elapsed_ms = (time.perf_counter() - t0) * 1000
            _check(result.body, gid, labels[gid])
            if n >= args.warmup:
                timed.append(elapsed_ms)
        results["store-only"] = _summary(timed)
    finally:
        server.should_exit = True
        thread.join(timeout=30)

    print(f"\nelement lookup by GlobalId through /sparql ({args.store} store, {triples:,} triples), "
          f"target p95 < {TARGET_P95_MS:g} ms")  # fmt: skip
    print(f"{'path':<11} {'n':>6} {'mean':>8} {'p50':>8} {'p95':>8} {'p99':>8} {'max':>8}  (ms)")
    for path, figures in results.items():
        print(f"{path:<11} {figures['n']:>6} {figures['mean_ms']:>8.2f} {figures['p50_ms']:>8.2f} "
              f"{figures['p95_ms']:>8.2f} {figures['p99_ms']:>8.2f} {figures['max_ms']:>8.2f}  "
              f"{'meets' if figures['p95_ms'] < TARGET_P95_MS else 'MISSES'} target")  # fmt: skip

    OUT.parent.mkdir(parents=True, exist_ok=True)
    report = {
        "benchmark": "sparql_lookup",
        "store": args.store,
        "triples": triples,
        "named_graphs": MODELS,
        "elements": len(global_ids),
        "load_s": load_s,
        "target_p95_ms": TARGET_P95_MS,
        "paths": results,
        "query": LOOKUP,
        "machine": {"python": host.python_version(), "cpu_count": os.cpu_count(), "platform": host.platform()},
    }
    out = OUT if args.store == "embedded" else OUT.with_name(f"sparql_lookup_{args.store}.json")
    out.write_text(json.dumps(report, indent=2) + "\n")
    print(f"\nwrote {out.relative_to(OUT.parents[2])}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
