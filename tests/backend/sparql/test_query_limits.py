"""Query limits that hold, against a real ``campata serve`` (embedded store, and remote over a real
``oxigraph serve``): a query past its time or memory limit is stopped with its worker process, one
user runs a bounded number of queries at once, and the endpoint keeps answering everyone else.

Over a remote store the platform stops its side (the worker that sent the query is killed, which
closes the connection) but the SPARQL server goes on evaluating what it was sent: Oxigraph 0.5 does
not cancel a query when its client goes (oxigraph issue #1874) and its ``--timeout-s`` does not stop
an evaluation that has no solution yet (measured with 0.5.13). Another user's query then shares the
server's CPU with those evaluations: answered, but not within a bound the platform can promise.

The data is 10,000 triples in a scene graph a viewer reads: a two-way cross product is 10^8
solutions, a three-way one 10^12. Regression (2026-12-20): four such queries with ``timeout=2``
from one viewer got their 503 while the evaluation went on in the server's threads, holding every
query worker; every query after them waited 30 s and failed until a restart. One ``ORDER BY`` over
a cross product took the server from 150 MB to 3-5.5 GB.
"""

from __future__ import annotations

import os
import threading
import time
from collections.abc import Iterator
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass, field
from pathlib import Path

import httpx
import pytest

from campata.auth.roles import Role
from campata.auth.testing import bearer, create_user_with_token
from campata.config import Settings
from campata.platform import open_platform
from campata import vocab
from campata.services.scenes import create_scene

from tests.backend.servers import campata_server, oxigraph_server
from tests.backend.services.helpers import TEST_PEPPER, settings_for

pytestmark = pytest.mark.slow

TRIPLES = 10_000
WORKER_MODULE = "campata.stores.graph.query_workers"
THREE_WAY = "?a ?b ?c . ?d ?e ?f . ?g ?h ?i"
CARTESIAN_PRODUCTS = [
    f"SELECT (COUNT(*) AS ?n) WHERE {{ {THREE_WAY} }}",
    f"SELECT ?c (COUNT(?f) AS ?n) WHERE {{ {THREE_WAY} }} GROUP BY ?c",
    f"SELECT * WHERE {{ {THREE_WAY} FILTER(STRLEN(CONCAT(STR(?c), STR(?f), STR(?i))) < 0) }}",
    f"ASK {{ {THREE_WAY} FILTER(STRLEN(CONCAT(STR(?c), STR(?f), STR(?i))) < 0) }}",
]
"""Four cartesian products, none with a first solution before the whole product is evaluated."""
ORDER_BY_CROSS_PRODUCT = "SELECT * WHERE { ?a ?b ?c . ?d ?e ?f } ORDER BY ?c ?f"


@dataclass
class Served:
    kind: str
    """"embedded" or "remote" (the graph store of the server)."""
    url: str
    pid: int
    viewer: dict[str, str] = field(repr=False)
    """Authorization of the viewer sending the expensive queries."""
    other: dict[str, str] = field(repr=False)
    """Authorization of another viewer."""
    settings: Settings = field(repr=False)


def _load(settings: Settings) -> None:
    """A scene (the viewers' organisation reads its graph) with TRIPLES more triples in its graph."""
    platform = open_platform(settings, start_jobs=False)
    try:
        scene = create_scene(platform, "Cross products")
        body = "\n".join(f'<urn:x-test:s{i}> <urn:x-test:p{i % 7}> "{i}" .' for i in range(TRIPLES))
        platform.graph.update(f"INSERT DATA {{ GRAPH <{vocab.scene_iri(scene.id)}> {{\n{body}\n}} }}")
    finally:
        platform.close()


@pytest.fixture(scope="module", params=["embedded", "remote"])
def served(request: pytest.FixtureRequest, tmp_path_factory: pytest.TempPathFactory) -> Iterator[Served]:
    tmp = tmp_path_factory.mktemp(f"limits-{request.param}")
    env = {"CAMPATA_DATA_DIR": str(tmp / "data"), "CAMPATA_SECRET_KEY": TEST_PEPPER}
    with _graph_server(request.param, tmp) as graph_env:
        env.update(graph_env)
        settings = settings_for(tmp / "data", **{k.removeprefix("CAMPATA_").lower(): v for k, v in graph_env.items()})
        _load(settings)
        _, viewer = create_user_with_token(settings, "vera", Role.VIEWER)
        _, other = create_user_with_token(settings, "otto", Role.VIEWER)
        with campata_server(tmp, env) as server:
            served = Served(request.param, f"{server.url}/sparql", server.pid, bearer(viewer), bearer(other), settings)
            _warm(served)
            yield served


def _graph_server(kind: str, tmp: Path):
    import contextlib

    if kind == "embedded":
        return contextlib.nullcontext({})

    @contextlib.contextmanager
    def remote() -> Iterator[dict[str, str]]:
        # A server of its own: Oxigraph 0.5 goes on evaluating a query whose connection is closed
        # (oxigraph issue #1874; its --timeout-s does not stop these either), until it is stopped.
        with oxigraph_server(tmp / "oxigraph") as endpoint:
            yield {"CAMPATA_GRAPH": "sparql", "CAMPATA_GRAPH_QUERY_URL": endpoint.query_url,
                   "CAMPATA_GRAPH_UPDATE_URL": endpoint.update_url, "CAMPATA_GRAPH_STORE_URL": endpoint.store_url}

    return remote()


# ---- the server's processes ---------------------------------------------------------------------


def _children(pid: int) -> list[int]:
    found = []
    for task in Path(f"/proc/{pid}/task").glob("*"):
        try:
            found += [int(c) for c in (task / "children").read_text().split()]
        except OSError:
            continue
    return found


def _tree(pid: int) -> list[int]:
    """``pid`` and all its descendants."""
    pids, todo = [], [pid]
    while todo:
        current = todo.pop()
        pids.append(current)
        todo += _children(current)
    return pids


def _cmdline(pid: int) -> str:
    try:
        return Path(f"/proc/{pid}/cmdline").read_bytes().replace(b"\0", b" ").decode()
    except OSError:
        return ""


def _workers(served: Served) -> set[int]:
    return {pid for pid in _children(served.pid) if WORKER_MODULE in _cmdline(pid)}


def _rss_mb(pids: list[int]) -> float:
    total = 0
    for pid in pids:
        try:
            total += int(Path(f"/proc/{pid}/statm").read_text().split()[1])
        except OSError:
            continue  # ended meanwhile
    return total * os.sysconf("SC_PAGE_SIZE") / 2**20


def _warm(served: Served) -> None:
    """Ask once, then wait until the server has all its query workers (its steady state)."""
    assert _ask(served, served.other, timeout_s=60).status_code == 200
    deadline = time.monotonic() + 60
    while len(_workers(served)) < served.settings.sparql_workers:
        assert time.monotonic() < deadline, f"the server started {len(_workers(served))} query workers"
        time.sleep(0.1)


def _ask(served: Served, headers: dict[str, str], timeout_s: float) -> httpx.Response:
    return httpx.get(served.url, params={"query": "ASK {}"}, headers=headers, timeout=timeout_s)


def _query(served: Served, text: str, timeout: int) -> httpx.Response:
    return httpx.post(served.url, data={"query": text, "timeout": str(timeout)}, headers=served.viewer, timeout=60)


# ---- the tests ----------------------------------------------------------------------------------


def test_four_cartesian_products_past_their_limit_leave_the_endpoint_answering_another_user(served: Served) -> None:
    _warm(served)
    workers_before = _workers(served)
    with ThreadPoolExecutor(len(CARTESIAN_PRODUCTS)) as pool:
        answers = [pool.submit(_query, served, text, 2) for text in CARTESIAN_PRODUCTS]
        time.sleep(0.5)  # the products are running: another viewer is answered meanwhile
        during = _ask(served, served.other, timeout_s=_answer_bound_s(served))
        answers = [a.result() for a in answers]
    assert during.status_code == 200 and during.json()["boolean"] is True

    per_user = served.settings.sparql_queries_per_user
    stopped = [a for a in answers if a.status_code == 503]
    refused = [a for a in answers if a.status_code == 429]
    assert (len(stopped), len(refused)) == (per_user, len(CARTESIAN_PRODUCTS) - per_user), [a.text for a in answers]
    assert all("limit" in a.json()["detail"] for a in stopped)
    assert all(int(a.headers["Retry-After"]) >= 1 for a in refused)

    # Then another user, and the same one, are answered at once; the workers that ran the products
    # are gone (their evaluation with them).
    started = time.monotonic()
    after = _ask(served, served.other, timeout_s=_answer_bound_s(served))
    assert after.status_code == 200 and time.monotonic() - started < _answer_bound_s(served)
    assert _ask(served, served.viewer, timeout_s=_answer_bound_s(served)).status_code == 200
    assert len(workers_before - _workers(served)) >= per_user


def _answer_bound_s(served: Served) -> float:
    """How soon another query is answered: 1 s where the platform evaluates (embedded); over a
    remote store, whenever the server gets to it beside the evaluations it goes on with (module doc)."""
    return 1.0 if served.kind == "embedded" else 30.0


def test_an_order_by_over_a_cross_product_leaves_the_server_memory_where_it_started(served: Served) -> None:
    _warm(served)
    start_mb = _rss_mb(_tree(served.pid))
    peak_mb = start_mb
    done = threading.Event()

    def watch() -> None:
        nonlocal peak_mb
        while not done.is_set():
            peak_mb = max(peak_mb, _rss_mb(_tree(served.pid)))
            time.sleep(0.05)

    watcher = threading.Thread(target=watch)
    watcher.start()
    try:
        answer = _query(served, ORDER_BY_CROSS_PRODUCT, 3)
    finally:
        done.set()
        watcher.join()
    assert answer.status_code == 503 and "limit" in answer.json()["detail"], answer.text
    end_mb = _rss_mb(_tree(served.pid))
    assert end_mb - start_mb < 200, f"server and workers: {start_mb:.0f} MB before, {end_mb:.0f} MB after"
    # While it ran: within the query's memory limit (a worker starting meanwhile counted in the margin).
    assert peak_mb - start_mb < served.settings.sparql_memory_limit_mb + 150, f"peak {peak_mb:.0f} MB"
