"""Graph store benchmark: loading, replacing and dropping one model graph, on both graph stores.

For N triples shaped like a converted IFC model (elements with a type, a GlobalId, a name, a few
typed property values), written once to an N-Triples file, it times on the embedded pyoxigraph store
(on disk) and on the remote store against ``oxigraph serve`` on loopback:

* ``load_new_s``: :meth:`replace_graph` of a graph that does not exist yet (bulk load);
* ``replace_existing_s``: :meth:`replace_graph` of that graph again with the same file (the embedded
  store backs the old content up, removes it, bulk-loads the new one);
* ``lookup_p50_ms`` / ``lookup_p95_ms``: 200 element lookups by GlobalId through :meth:`query`;
* ``drop_s``: :meth:`drop_graph`.

Run: ``.venv/bin/python -m bench.graph_store_replace [--triples N]``; prints the figures and writes
``bench/out/graph_store_replace.json``.
"""

from __future__ import annotations

import argparse
import json
import platform as host
import random
import statistics
import tempfile
import time
from pathlib import Path

from campata.stores.graph.base import GraphStore, RdfFormat, ResultFormat
from campata.stores.graph.embedded import EmbeddedGraphStore
from campata.stores.graph.remote import RemoteGraphStore

OUT = Path(__file__).resolve().parent / "out" / "graph_store_replace.json"
GRAPH = "https://campata.example/graph/model/bench"
EX = "https://campata.example/model/bench/"
IFC = "https://standards.buildingsmart.org/IFC/DEV/IFC4_3/ADD2/OWL#"
XSD = "http://www.w3.org/2001/XMLSchema#"
TRIPLES_PER_ELEMENT = 8


def write_model(path: Path, n_triples: int) -> int:
    """Write about ``n_triples`` triples; returns the number of elements."""
    n_elements = max(1, n_triples // TRIPLES_PER_ELEMENT)
    with open(path, "w", encoding="utf-8") as out:
        for i in range(n_elements):
            e = f"<{EX}e{i}>"
            out.write(f"{e} <http://www.w3.org/1999/02/22-rdf-syntax-ns#type> <{IFC}IfcBeam> .\n")
            out.write(f'{e} <{EX}globalId> "G{i:021d}" .\n')
            out.write(f'{e} <{EX}name> "Beam {i}" .\n')
            out.write(f'{e} <{EX}length> "{12.5 + i % 7}"^^<{XSD}double> .\n')
            out.write(f'{e} <{EX}storey> <{EX}storey{i % 12}> .\n')
            out.write(f'{e} <{EX}loadBearing> "true"^^<{XSD}boolean> .\n')
            out.write(f'{e} <{EX}material> "C35/45"@en .\n')
            out.write(f'{e} <{EX}index> "{i}"^^<{XSD}integer> .\n')
    return n_elements


def measure(store: GraphStore, model: Path, n_elements: int) -> dict[str, float]:
    started = time.perf_counter()
    store.replace_graph(GRAPH, model, RdfFormat.NTRIPLES)
    load_new_s = time.perf_counter() - started
    triples = store.triple_count(GRAPH)

    started = time.perf_counter()
    store.replace_graph(GRAPH, model, RdfFormat.NTRIPLES)
    replace_existing_s = time.perf_counter() - started

    rng = random.Random(1)
    lookups_ms = []
    for _ in range(200):
        global_id = f"G{rng.randrange(n_elements):021d}"
        query = f'SELECT ?e ?name WHERE {{ ?e <{EX}globalId> "{global_id}" ; <{EX}name> ?name }}'
        t0 = time.perf_counter()
        store.query(query, ResultFormat.JSON, timeout_s=10, limit=1000)
        lookups_ms.append((time.perf_counter() - t0) * 1000)
    lookups_ms.sort()

    started = time.perf_counter()
    store.drop_graph(GRAPH)
    drop_s = time.perf_counter() - started
    return {
        "triples": triples,
        "load_new_s": round(load_new_s, 3),
        "load_triples_per_s": round(triples / load_new_s),
        "replace_existing_s": round(replace_existing_s, 3),
        "lookup_p50_ms": round(statistics.median(lookups_ms), 3),
        "lookup_p95_ms": round(lookups_ms[int(0.95 * len(lookups_ms)) - 1], 3),
        "drop_s": round(drop_s, 3),
    }


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--triples", type=int, default=200_000)
    args = parser.parse_args()

    from tests.backend.servers import oxigraph_server  # the same server the tests start

    results: dict[str, object] = {"host": host.node(), "python": host.python_version(), "requested_triples": args.triples}
    with tempfile.TemporaryDirectory(prefix="campata-bench-graph-") as tmp_name:
        tmp = Path(tmp_name)
        model = tmp / "model.nt"
        n_elements = write_model(model, args.triples)
        results["model_bytes"] = model.stat().st_size

        embedded = EmbeddedGraphStore(tmp / "graph")
        try:
            results["embedded"] = measure(embedded, model, n_elements)
        finally:
            embedded.close()

        with oxigraph_server(tmp / "server") as endpoint:
            remote = RemoteGraphStore(*endpoint, timeout_s=600)
            try:
                results["remote_oxigraph_serve"] = measure(remote, model, n_elements)
            finally:
                remote.close()

    for name in ("embedded", "remote_oxigraph_serve"):
        figures = results[name]
        print(f"{name}: " + ", ".join(f"{k}={v}" for k, v in figures.items()))  # type: ignore[union-attr]
    OUT.parent.mkdir(parents=True, exist_ok=True)
    OUT.write_text(json.dumps(results, indent=2) + "\n")
    print(f"wrote {OUT}")


if __name__ == "__main__":
    main()
