"""Worker side: run one task under a deadline and report an :class:`Outcome`.

This is the only code that runs in a worker (a spawned local process, a Dask worker, or this
process for ``workers=1``). The command module is imported by path, its ``run`` creates its own
world (one PyBullet client per run, in this process), and the record comes back as plain JSON
types. Nothing here touches the results store: only the parent writes, so a worker orphaned by a
``kill -9`` of the sweep can never leave a half-written result behind.

Deadlines. A run past its timeout is interrupted with :class:`RunTimeout`:

* in a process's main thread (local workers) by ``SIGALRM`` — this also cuts a ``sleep`` short;
* in other threads (Dask runs tasks in a thread pool) by an asynchronous exception, which lands at
  the next Python bytecode.

A run stuck in C code for :func:`hard_grace` more seconds is beyond both, so the worker process
exits (status ``EXIT_HARD_TIMEOUT``): the local backend sees its pool break and records the run as a
timeout; a Dask nanny restarts the worker.
"""

from __future__ import annotations

import ctypes
import os
import signal
import socket
import threading
import time
import traceback
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Any, TypeVar

from marsbullet.runs import run_module
from marsbullet.sweep.spec import Task

T = TypeVar("T")

EXIT_HARD_TIMEOUT = 75


def hard_grace(timeout: float) -> float:
    """Seconds a run may stay stuck past its timeout (e.g. in a C call) before its process exits:
    a quarter of the timeout, between 1 and 10 s."""
    return min(10.0, max(1.0, 0.25 * timeout))


STATUSES = ("ok", "error", "timeout", "crashed")


class RunTimeout(BaseException):
    """Raised inside a run that exceeded its timeout (a BaseException: ``except Exception``
    in run code must not swallow it)."""


@dataclass(frozen=True)
class Outcome:
    """What a worker reports for one task. ``record`` is None unless ``status == "ok"``."""

    key: str
    status: str
    record: dict[str, Any] | None
    error: str | None
    elapsed_s: float
    cpu_s: float
    worker: str
    #: an output of a finished run that could not be written (its kept trace): the run is still
    #: ``ok`` and its record kept; the sweep exits "partial" (docs/sweeps.md)
    output_error: str | None = None


def _worker_id() -> str:
    return f"{socket.gethostname()}:{os.getpid()}"


def _check_content(task: Task) -> None:
    """The input files are still what the run's key says (a map edited since the sweep began
    would otherwise be stored under the old content's key)."""
    if not task.content:
        return
    from marsbullet.core.paths import file_sha256

    for name, digest in task.content.items():
        if file_sha256(task.params[name], name) != digest:
            raise ValueError(f"{name}: {task.params[name]} changed since the sweep started")


def _run_module(task: Task) -> tuple[dict[str, Any], str | None]:
    """The run's record, and why its trace could not be kept (None if it was, or none asked)."""
    _check_content(task)
    if task.trace_dir is None:
        return run_module(task.module, task.params, task.seed), None
    from marsbullet.video.trace import TraceWriter  # only sweeps that keep traces pay for it

    writer = TraceWriter()  # saved after the run: a trace that cannot be written loses no run
    record = run_module(task.module, task.params, task.seed, hooks=[writer])
    path = Path(task.trace_dir) / f"{task.key}.npz"
    try:
        writer.save(path)
    except Exception as exc:
        reason = getattr(exc, "strerror", None) or str(exc).strip() or type(exc).__name__
        return record, f"trace not written to {path}: {reason}"
    return record, None


def _with_alarm(fn: Callable[[], T], timeout: float) -> T:
    def on_alarm(signum: int, frame: Any) -> None:
        raise RunTimeout(f"run exceeded its timeout of {timeout:g} s")

    previous = signal.signal(signal.SIGALRM, on_alarm)
    try:
        signal.setitimer(signal.ITIMER_REAL, timeout)
        try:
            return fn()
        finally:
            signal.setitimer(signal.ITIMER_REAL, 0)
    finally:
        signal.signal(signal.SIGALRM, previous)


def _set_async_exc(thread_id: int, exc: type[BaseException] | None) -> None:
    ctypes.pythonapi.PyThreadState_SetAsyncExc(
        ctypes.c_ulong(thread_id), ctypes.py_object(exc) if exc is not None else None
    )


def _with_async_exc(fn: Callable[[], T], timeout: float) -> T:
    thread_id = threading.get_ident()
    lock = threading.Lock()
    state = {"done": False}

    def fire() -> None:
        with lock:
            if not state["done"]:
                _set_async_exc(thread_id, RunTimeout)

    timer = threading.Timer(timeout, fire)
    timer.daemon = True
    timer.start()
    try:
        return fn()
    finally:
        timer.cancel()
        # The exception may still be pending: once ``done`` is set it cannot be armed again,
        # and clearing it makes sure it never lands in the caller (e.g. Dask's own code).
        while True:
            try:
                with lock:
                    state["done"] = True
                    _set_async_exc(thread_id, None)
                break
            except RunTimeout:
                continue  # landed while clearing; the run is over either way


def call_with_deadline(fn: Callable[[], T], timeout: float | None, hard_exit: bool = True) -> T:
    """``fn()``, interrupted with RunTimeout after ``timeout`` seconds (None: no limit).

    With ``hard_exit`` the process exits if the run is still stuck ``hard_grace`` seconds later
    (only for worker processes: never in the sweep's own process).
    """
    if timeout is None:
        return fn()
    if timeout <= 0:
        raise ValueError("timeout must be positive")
    hard = threading.Timer(timeout + hard_grace(timeout), os._exit, (EXIT_HARD_TIMEOUT,))
    hard.daemon = True
    if hard_exit:
        hard.start()
    try:
        if threading.current_thread() is threading.main_thread() and hasattr(signal, "setitimer"):
            return _with_alarm(fn, timeout)
        return _with_async_exc(fn, timeout)
    finally:
        hard.cancel()


def execute_task(task: Task, timeout: float | None = None, hard_exit: bool = True) -> Outcome:
    """Run ``task`` and report how it went; never raises for a failing or hanging run."""
    wall, cpu = time.perf_counter(), time.process_time()
    record: dict[str, Any] | None = None
    error: str | None = None
    output_error: str | None = None
    try:
        record, output_error = call_with_deadline(lambda: _run_module(task), timeout, hard_exit)
        status = "ok"
    except RunTimeout as exc:
        status, error = "timeout", str(exc)
    except (Exception, SystemExit):
        status, error = "error", traceback.format_exc(limit=20)
    return Outcome(
        key=task.key,
        status=status,
        record=record,
        error=error,
        elapsed_s=time.perf_counter() - wall,
        cpu_s=time.process_time() - cpu,
        worker=_worker_id(),
        output_error=output_error,
    )


def execute_raising(
    task: Task, timeout: float | None = None, hard_exit: bool = True
) -> dict[str, Any]:
    """Run ``task`` and return its record; a failing run raises (``map_runs`` semantics)."""
    return call_with_deadline(lambda: _run_module(task), timeout, hard_exit)[0]
