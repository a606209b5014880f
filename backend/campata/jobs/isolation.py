"""Run a heavy, crash-prone function (the IFC converter) in a child process, with progress.

ifcopenshell's geometry kernel holds the GIL for long stretches and can abort the whole process on
a malformed file; running it in a child keeps the API responsive and turns a crash into an error
(:class:`ChildCrashedError`) instead of a dead server. The child is started with ``spawn``, so it
inherits no open stores, threads or locks of the parent.

Progress calls in the child are forwarded to the parent's ``progress`` callable; the parent can
cancel (the child is terminated).
"""

from __future__ import annotations

import importlib
import multiprocessing
import pickle
import queue
from collections.abc import Callable
from typing import Any, Protocol

from campata.jobs.runner import JobCancelledError

_CTX = multiprocessing.get_context("spawn")


class _Flag(Protocol):
    def is_set(self) -> bool: ...


class ChildCrashedError(RuntimeError):
    """The child process stopped without an answer (killed, out of memory, aborted)."""


class RemoteError(RuntimeError):
    """An exception from the child that could not be sent back as itself."""

    def __init__(self, type_name: str, message: str):
        self.type_name = type_name
        super().__init__(message)


def _child(target: str, kwargs: dict[str, Any], out: Any) -> None:
    module_name, _, func_name = target.rpartition(".")
    func = getattr(importlib.import_module(module_name), func_name)

    def progress(*args: Any) -> None:
        out.put(("progress", args))

    try:
        result = func(progress=progress, **kwargs)
    except BaseException as e:  # noqa: BLE001 - every failure must reach the parent
        try:
            pickle.dumps(e)
            out.put(("error", e))
        except Exception:
            out.put(("error", RemoteError(type(e).__name__, str(e))))
        return
    out.put(("result", result))


def call_in_child(
    target: str,
    kwargs: dict[str, Any],
    *,
    progress: Callable[..., None] | None = None,
    cancel: _Flag | None = None,
    poll_s: float = 0.2,
) -> Any:
    """Call ``target`` (``"package.module.function"``) with ``progress=`` and ``kwargs`` in a child
    process and return its result; re-raise its exception. ``progress`` runs in the calling thread
    and may raise to abort (the child is then terminated)."""
    out = _CTX.Queue()
    proc = _CTX.Process(target=_child, args=(target, kwargs, out), daemon=True)
    proc.start()
    try:
        while True:
            if cancel is not None and cancel.is_set():
                raise JobCancelledError("the platform is stopping")
            try:
                kind, value = out.get(timeout=poll_s)
            except queue.Empty:
                if not proc.is_alive():
                    # drain what the child may have sent just before exiting
                    try:
                        kind, value = out.get(timeout=1.0)
                    except queue.Empty:
                        raise ChildCrashedError(
                            f"the worker process stopped unexpectedly (exit code {proc.exitcode})"
                        ) from None
                else:
                    continue
            if kind == "progress":
                if progress is not None:
                    progress(*value)
            elif kind == "result":
                return value
            elif kind == "error":
                raise value
    finally:
        if proc.is_alive():
            proc.terminate()
        proc.join(5.0)
        out.close()
