"""Query workers: SPARQL queries from clients run in worker processes that are killed when they
overrun, so a time limit and a memory limit really hold.

pyoxigraph cannot stop a query once evaluation has started (no cancellation in its Python API), and
a thread cannot be killed: a runaway query in a thread keeps its CPU and its memory after its caller
has had a 503. Here each query slot is a worker process (``python -m
campata.stores.graph.query_workers``) that answers one query at a time over a socket pair:

* **Time limit.** The supervisor (:class:`QueryWorkers`, in the serving process) waits for the
  answer until the query's deadline; past it, the worker is killed (SIGKILL) and a fresh one is
  started in the background. The caller gets :class:`SparqlTimeoutError` at the deadline, and the
  evaluation is gone with its process.
* **Memory limit.** Before each query the worker caps its own address space (``RLIMIT_AS``,
  setrlimit(2)) at what it uses now plus the query's allowance; an allocation past it fails, the
  worker ends, and the caller gets :class:`QueryMemoryError`. The limit is lifted again to send the
  answer. A worker whose memory stays grown by more than one allowance after a query answers it
  and ends (a fresh one takes its place), so the caps cannot creep up query after query.
* **Isolation.** Workers start with ``spawn`` semantics (a new interpreter: no stores, threads or
  locks of the server) and die with the server (``PR_SET_PDEATHSIG``). A worker that crashes is
  replaced like one that overran; the others go on answering.

What a worker reads is named by a :class:`WorkerReader` (picklable): a read-only snapshot of the
embedded store (:meth:`EmbeddedGraphStore.worker_reader`) or the remote endpoints
(:meth:`RemoteGraphStore.worker_reader`). A worker keeps the last reader it opened and opens another
only when asked for a different one.

One pool serves the whole process (:func:`shared_query_workers`): the workers are warm across
stores and requests, and the slot count is the most any caller asked for. Linux only (the memory
cap reads ``/proc/self/statm``; the platform's images are Linux).
"""

from __future__ import annotations

import contextlib
import os
import resource
import signal
import socket
import subprocess
import sys
import threading
import time
from collections.abc import Iterator
from dataclasses import dataclass
from multiprocessing.connection import Connection
from typing import Protocol

from .base import (
    Dataset,
    GraphStore,
    GraphStoreError,
    ResultFormat,
    SerializedResult,
    SparqlTimeoutError,
)

READY_TIMEOUT_S = 60.0
"""A worker that has not said it is ready after this long is given up (and another one started)."""


class QueryMemoryError(Exception):
    """The query needed more memory than its limit; its worker was stopped (maps to 503)."""


class QueryWorkersBusyError(SparqlTimeoutError):
    """Every worker stayed busy until the query's deadline (maps to 503 with Retry-After)."""


class WorkerReader(Protocol):
    """What a worker process opens to answer queries: picklable, with a ``key`` telling two
    readers of the same data apart from readers of different data."""

    @property
    def key(self) -> tuple[object, ...]: ...

    def open(self) -> GraphStore:
        """Open the store in the worker (called there, before the query's memory limit is set)."""

    def prepare(self, store: GraphStore) -> None:
        """Adjust an opened store for this request (the embedded snapshot's hidden graphs)."""


@dataclass(frozen=True)
class QueryCall:
    """One query as the worker runs it: :meth:`GraphStore.query` with these arguments."""

    query: str
    result_format: ResultFormat
    limit: int | None = None
    dataset: Dataset | None = None


# ---- the supervisor (in the serving process) ----------------------------------------------------


class _Worker:
    """One worker process and the supervisor's end of its socket pair."""

    def __init__(self) -> None:
        parent_end, child_end = socket.socketpair()
        # glibc: fewer 64 MB arenas reserved per thread; Rust: no backtrace when an allocation fails.
        env = {**os.environ, "MALLOC_ARENA_MAX": "2", "RUST_BACKTRACE": "0"}
        try:
            self.process = subprocess.Popen(
                [sys.executable, "-m", "campata.stores.graph.query_workers", str(child_end.fileno()), str(os.getpid())],
                pass_fds=(child_end.fileno(),), stdin=subprocess.DEVNULL, stdout=subprocess.DEVNULL, env=env,
            )
        finally:
            child_end.close()
        self.connection = Connection(parent_end.detach())

    @property
    def pid(self) -> int:
        return self.process.pid

    def wait_ready(self, timeout_s: float) -> bool:
        try:
            return self.connection.poll(timeout_s) and self.connection.recv() == "ready"
        except (EOFError, OSError):
            return False

    def kill(self) -> None:
        with contextlib.suppress(ProcessLookupError):
            self.process.kill()
        self.process.wait()
        self.connection.close()


class QueryWorkers:
    """A pool of at most ``size`` worker processes, one query each at a time (see module doc).

    Workers are started on demand (all ``size`` once the first query comes, in the background) and
    replaced as soon as one is killed, so that a burst of overrunning queries leaves warm workers
    for the next callers."""

    def __init__(self, size: int) -> None:
        if size < 1:
            raise ValueError(f"a query worker pool needs at least one worker, not {size}")
        self.size = size
        self._idle: list[_Worker] = []
        self._busy: set[_Worker] = set()
        self._starting = 0
        self._closed = False
        self._changed = threading.Condition()
        self._spawner: threading.Thread | None = None

    def run(self, reader: WorkerReader, call: QueryCall, *, timeout_s: float, memory_limit_mb: int) -> SerializedResult:
        """The answer of ``call`` from a worker reading ``reader``, within ``timeout_s`` seconds
        (waiting for a free worker included) and ``memory_limit_mb`` of memory beyond what the
        worker holds before the query.

        Raises what :meth:`GraphStore.query` raises for bad queries, SparqlTimeoutError past the
        deadline, QueryMemoryError past the memory limit, GraphStoreError when a worker fails."""
        if not (timeout_s > 0 and timeout_s < float("inf")):
            raise ValueError(f"timeout_s must be a positive number of seconds, not {timeout_s!r}")
        if memory_limit_mb < 1:
            raise ValueError(f"memory_limit_mb must be at least 1, not {memory_limit_mb!r}")
        deadline = time.monotonic() + timeout_s
        worker = self._acquire(deadline, timeout_s)
        while worker.process.poll() is not None:  # ended while idle (killed from outside): take another
            self._release(worker, keep=False)
            worker = self._acquire(deadline, timeout_s)
        keep = False
        try:
            try:
                worker.connection.send((reader, call, memory_limit_mb * 1024 * 1024))
                if not worker.connection.poll(max(deadline - time.monotonic(), 0.0)):
                    raise SparqlTimeoutError(f"the query ran past its time limit of {timeout_s:g} s")
                kind, value = worker.connection.recv()
            except (EOFError, OSError):
                raise self._died(worker, memory_limit_mb) from None
            keep = kind not in ("memory", "last result")
            if kind in ("result", "last result"):
                return value
            if kind == "memory":
                raise QueryMemoryError(_memory_message(memory_limit_mb))
            raise value
        finally:
            self._release(worker, keep)

    def pids(self) -> list[int]:
        """Process ids of the live workers (for monitoring and tests)."""
        with self._changed:
            return [w.pid for w in (*self._idle, *self._busy)]

    def close(self) -> None:
        """Stop every worker; queries running now get GraphStoreError."""
        with self._changed:
            self._closed = True
            workers, self._idle = [*self._idle, *self._busy], []
            self._changed.notify_all()
        for worker in workers:
            worker.kill()

    # ---- slots ----------------------------------------------------------------------------------

    def _acquire(self, deadline: float, timeout_s: float) -> _Worker:
        with self._changed:
            self._fill()
            while not self._idle:
                if self._closed:
                    raise GraphStoreError("the query workers are stopped")
                remaining = deadline - time.monotonic()
                if remaining <= 0:
                    raise QueryWorkersBusyError(
                        f"the query ran past its time limit of {timeout_s:g} s waiting for a free query worker"
                    )
                self._changed.wait(remaining)
            worker = self._idle.pop()
            self._busy.add(worker)
            return worker

    def _release(self, worker: _Worker, keep: bool) -> None:
        with self._changed:
            self._busy.discard(worker)
            keep = keep and not self._closed
            if keep:
                self._idle.append(worker)
            else:
                self._fill()
            self._changed.notify_all()
        if not keep:
            worker.kill()

    def _missing(self) -> int:
        return self.size - len(self._idle) - len(self._busy) - self._starting

    def _fill(self) -> None:
        """Have the spawner start workers up to ``size`` (the condition's lock is held)."""
        if self._closed or self._missing() <= 0:
            return
        if self._spawner is None or not self._spawner.is_alive():
            # One long-lived thread starts every worker: PR_SET_PDEATHSIG fires when the *thread*
            # that started a child ends (prctl(2)), so a short-lived one would take its workers along.
            self._spawner = threading.Thread(target=self._spawn_forever, name="campata-query-workers", daemon=True)
            self._spawner.start()
        self._changed.notify_all()

    def _spawn_forever(self) -> None:
        while True:
            with self._changed:
                while not self._closed and self._missing() <= 0:
                    self._changed.wait()
                if self._closed:
                    return
                self._starting += 1
            worker: _Worker | None = None
            try:
                worker = _Worker()
                ready = worker.wait_ready(READY_TIMEOUT_S)
            except OSError:
                ready = False
            with self._changed:
                self._starting -= 1
                if ready and not self._closed:
                    self._idle.append(worker)  # type: ignore[arg-type]
                    worker = None
                self._changed.notify_all()
            if worker is not None:
                worker.kill()
                time.sleep(1.0)  # a worker that cannot start: do not spin

    def _died(self, worker: _Worker, memory_limit_mb: int) -> Exception:
        code = worker.process.wait()
        if code == -signal.SIGABRT:  # an allocation past RLIMIT_AS aborts (Rust's allocation-failure handler)
            return QueryMemoryError(_memory_message(memory_limit_mb))
        from campata.jobs.isolation import crash_description

        return GraphStoreError(f"the query worker stopped without an answer ({crash_description(code)})")


def _memory_message(limit_mb: int) -> str:
    return f"the query needed more than its memory limit of {limit_mb} MB"


_shared: QueryWorkers | None = None
_shared_lock = threading.Lock()


def shared_query_workers(size: int) -> QueryWorkers:
    """The process's pool, with at least ``size`` workers (it grows when a caller asks for more)."""
    global _shared
    with _shared_lock:
        if _shared is None or _shared._closed:
            _shared = QueryWorkers(size)
        elif size > _shared.size:
            _shared.size = size
        return _shared


# ---- the worker (its own process) ---------------------------------------------------------------


def _address_space_bytes() -> int:
    """This process's virtual memory size now (``VmSize`` of /proc/self/statm, in pages)."""
    with open("/proc/self/statm") as statm:
        return int(statm.read().split()[0]) * os.sysconf("SC_PAGE_SIZE")


@contextlib.contextmanager
def _address_space_limit(extra_bytes: int) -> Iterator[None]:
    """Cap the address space at its size now plus ``extra_bytes`` (setrlimit(2) RLIMIT_AS, soft
    limit only, so it can be lifted again); lift it on the way out."""
    _, hard = resource.getrlimit(resource.RLIMIT_AS)
    cap = _address_space_bytes() + extra_bytes
    resource.setrlimit(resource.RLIMIT_AS, (cap if hard == resource.RLIM_INFINITY else min(cap, hard), hard))
    try:
        yield
    finally:
        resource.setrlimit(resource.RLIMIT_AS, (hard, hard))


def serve(connection: Connection) -> None:
    """Answer requests from the supervisor until it closes the connection."""
    opened_key: tuple[object, ...] | None = None
    store: GraphStore | None = None
    opened_size = 0
    connection.send("ready")
    while True:
        try:
            reader, call, memory_limit_bytes = connection.recv()
        except EOFError:
            return
        try:
            if store is None or reader.key != opened_key:
                if store is not None:
                    store.close()
                store, opened_key = None, None
                store, opened_key = reader.open(), reader.key
                opened_size = _address_space_bytes()
            reader.prepare(store)
            with _address_space_limit(memory_limit_bytes):
                answer = store.query(call.query, call.result_format, limit=call.limit, dataset=call.dataset)
        except MemoryError:
            connection.send(("memory", None))
            return  # the interpreter may be short of memory anywhere now: start afresh
        except Exception as error:  # noqa: BLE001 - every failure goes back to the supervisor
            connection.send(("error", _sendable(error)))
            continue
        # Memory that stayed taken after the queries (a fragmented heap) would raise every later
        # query's cap: past one allowance of it, this worker answers and ends; a fresh one follows.
        if _address_space_bytes() > opened_size + memory_limit_bytes:
            connection.send(("last result", answer))
            return
        connection.send(("result", answer))


def _sendable(error: Exception) -> Exception:
    """``error`` without its traceback, or a GraphStoreError saying what it was when it cannot be pickled."""
    import pickle

    error.__traceback__ = None
    error.__cause__ = error.__context__ = None
    try:
        pickle.dumps(error)
    except Exception:  # noqa: BLE001 - any pickling failure
        return GraphStoreError(f"{type(error).__name__}: {error}")
    return error


def main(argv: list[str]) -> None:
    fd, parent_pid = int(argv[0]), int(argv[1])
    from campata.jobs.isolation import die_with_parent

    die_with_parent(parent_pid)
    signal.signal(signal.SIGINT, signal.SIG_IGN)  # a Ctrl-C at the server's terminal is the server's to handle
    serve(Connection(fd))


if __name__ == "__main__":
    main(sys.argv[1:])
