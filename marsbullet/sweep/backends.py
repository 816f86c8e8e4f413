"""Where tasks run: this process, local spawned worker processes, or a Dask cluster.

Every backend is a generator of ``(task, outcome)`` pairs in completion order; the runner writes
each one to the store as it arrives. None of them schedules anything itself: the local backend is
a ``concurrent.futures.ProcessPoolExecutor`` (spawn context, workers recycled after
``max_tasks_per_child`` runs so memory cannot creep), the Dask backend a ``distributed.Client``.

The local backend keeps one run queued per worker besides the running ones, so a worker never
waits for the parent between runs. When a worker process dies (a run stuck past its timeout
ends its own process, see :mod:`marsbullet.sweep.execute`; or native code crashed) the runs that
were in flight are re-run one at a time, before anything else: alone, a run's submission time is
its start time, so a run that breaks the pool again is recorded exactly — ``timeout`` if it was
past its deadline, else ``crashed`` — and the bystanders simply finish.
"""

from __future__ import annotations

import multiprocessing as mp
import os
import signal
import threading
import time
from collections import deque
from collections.abc import Callable, Iterator, Sequence
from concurrent.futures import FIRST_COMPLETED, Future, ProcessPoolExecutor, wait
from concurrent.futures.process import BrokenProcessPool
from typing import Any

from marsbullet.core.errors import InputError
from marsbullet.core.stdio import quiet_native_output
from marsbullet.sweep.execute import Outcome, execute_task, hard_grace
from marsbullet.sweep.shm import clean_stale_semaphores, tag_semaphores
from marsbullet.sweep.spec import Task

BACKENDS = ("local", "dask")

#: Seconds between checks for a wedged worker, and a worker's checks that its parent lives.
_POLL_S = 1.0
EXIT_ORPHANED = 76


def _failure(task: Task, status: str, message: str, elapsed: float) -> Outcome:
    return Outcome(task.key, status, None, message, elapsed, 0.0, "lost")


def run_inline(
    tasks: Sequence[Task], timeout: float | None = None
) -> Iterator[tuple[Task, Outcome]]:
    """Run tasks one after another in this process (debugging; ``--workers 0``)."""
    for task in tasks:
        yield task, execute_task(task, timeout, hard_exit=False)


def _init_worker(parent: int) -> None:
    """Worker initializer: exit when the sweep's process is gone; keep native chatter off the
    sweep's terminal.

    A worker holds both ends of the executor's queues, so it never sees EOF when the parent is
    killed (``kill -9``); without this it would sleep forever as an orphan.
    """
    quiet_native_output()
    # Ctrl-C reaches the whole foreground group: the sweep's process decides (it ends the
    # workers), so a worker idle in the pool's queue never prints a KeyboardInterrupt traceback.
    signal.signal(signal.SIGINT, signal.SIG_IGN)

    def watch() -> None:
        while os.getppid() == parent:
            time.sleep(_POLL_S)
        os._exit(EXIT_ORPHANED)

    threading.Thread(target=watch, name="marsbullet-parent-watch", daemon=True).start()


def _kill_workers(pool: ProcessPoolExecutor) -> None:
    # ProcessPoolExecutor gained kill_workers() only in Python 3.14; until then the process
    # table is the way to end workers that no longer answer.
    for proc in list(getattr(pool, "_processes", {}).values()):
        try:
            proc.kill()
        except (OSError, AttributeError):
            pass


def run_local(
    tasks: Sequence[Task],
    workers: int,
    timeout: float | None = None,
    max_tasks_per_child: int = 100,
    fn: Callable[[Task, float | None], Any] = execute_task,
    capture: bool = True,
) -> Iterator[tuple[Task, Any]]:
    """Run tasks on ``workers`` spawned processes.

    With ``capture`` (the sweep runner) ``fn`` reports failures itself and a dead worker becomes
    an outcome; without it (``map_runs``) any exception, a broken pool included, propagates.
    """
    if workers < 1:
        raise InputError("--workers", "the local backend needs at least one worker")
    # semaphores a kill -9 left behind: remove stale ones of ours, name ours so a later sweep can
    clean_stale_semaphores()
    tag_semaphores()
    ctx = mp.get_context("spawn")
    pending: deque[Task] = deque(tasks)
    suspects: deque[Task] = deque()  # shared a pool that broke: re-run alone
    idle_pools = 0  # pools that broke before any run came back: workers cannot start
    while pending or suspects:
        if idle_pools >= 3:
            raise RuntimeError("worker processes die before running anything (see stderr)")
        pool = ProcessPoolExecutor(
            max_workers=workers,
            mp_context=ctx,
            max_tasks_per_child=max_tasks_per_child,
            initializer=_init_worker,
            initargs=(os.getpid(),),
        )
        inflight: dict[Future, tuple[Task, float]] = {}
        clean = False
        solo = False  # a suspect is running: it runs alone

        def fill(pool: ProcessPoolExecutor, inflight: dict, solo: bool) -> bool:
            """Submit runs up to two per worker; returns whether a suspect is running (alone)."""
            while len(inflight) < 2 * workers and (pending or suspects) and not solo:
                source = suspects if suspects else pending
                if source is suspects and inflight:
                    break
                task = source.popleft()
                try:
                    inflight[pool.submit(fn, task, timeout)] = (task, time.monotonic())
                except BrokenProcessPool:
                    source.appendleft(task)  # never submitted: it goes to the next pool
                    raise
                solo = source is suspects
            return solo

        def refill(pool, inflight, solo: bool) -> tuple[bool, bool]:
            """fill() that reports a broken pool as (solo, True) when failures are captured."""
            try:
                return fill(pool, inflight, solo), False
            except BrokenProcessPool:
                if not capture:
                    raise
                return solo, True

        try:
            solo, broken = refill(pool, inflight, solo)
            while inflight and not broken:
                done, _ = wait(inflight, timeout=_POLL_S, return_when=FIRST_COMPLETED)
                finished = []
                for fut in done:
                    try:
                        result = fut.result()
                    except BrokenProcessPool:
                        if not capture:
                            raise
                        broken = True
                        continue
                    except Exception as exc:
                        if not capture:
                            raise
                        task, t0 = inflight[fut]
                        msg = f"{type(exc).__name__}: {exc}"
                        result = _failure(task, "error", msg, time.monotonic() - t0)
                    finished.append((inflight.pop(fut)[0], result))
                    idle_pools = 0
                    solo = solo and bool(inflight)
                if not broken:  # hand idle workers their next run before results are written
                    solo, broken = refill(pool, inflight, solo)
                yield from finished
                if not broken and timeout is not None:
                    # Backstop for a worker whose watchdog thread cannot run (C code holding
                    # the GIL): end the pool; the bookkeeping below sorts out who was stuck.
                    # A queued run may wait for one run ahead of it, hence twice the deadline.
                    limit = 2 * (timeout + 2 * hard_grace(timeout))
                    if any(time.monotonic() - t0 > limit for _, t0 in inflight.values()):
                        _kill_workers(pool)
            if broken:
                idle_pools += 1
                alone = len(inflight) == 1
                for task, t0 in inflight.values():
                    elapsed = time.monotonic() - t0
                    if not alone:
                        suspects.append(task)  # which one broke the pool? run each alone
                    elif timeout is not None and elapsed >= timeout + hard_grace(timeout):
                        msg = f"run stuck past its timeout of {timeout:g} s; worker process ended"
                        idle_pools = 0
                        yield task, _failure(task, "timeout", msg, elapsed)
                    else:
                        msg = "worker process died during the run (crash in native code?)"
                        idle_pools = 0
                        yield task, _failure(task, "crashed", msg, elapsed)
                inflight.clear()
            clean = True
        finally:
            if not clean:
                _kill_workers(pool)
            pool.shutdown(wait=clean, cancel_futures=True)


def _probe(address: str) -> None:
    """Fail fast, in one line, when nothing listens at a TCP scheduler address."""
    import socket

    from distributed.comm import get_address_host_port, parse_address

    try:
        scheme, _ = parse_address(address)
        if scheme not in ("tcp", "tls"):
            return  # inproc://, ucx://: let the Client judge
        host, port = get_address_host_port(address)
    except (ValueError, TypeError) as exc:
        raise InputError("--scheduler", f"not a scheduler address {address!r}: {exc}") from None
    try:
        socket.create_connection((host, port), timeout=5).close()
    except OSError as exc:
        raise InputError("--scheduler", f"cannot reach Dask scheduler {address}: {exc}") from None


def _dask_client(workers: int, scheduler: str | None):
    """A Client on ``scheduler``, or on a LocalCluster of ``workers`` processes (loopback)."""
    import dask
    from distributed import Client, LocalCluster

    if scheduler:
        _probe(scheduler)
        try:
            return Client(scheduler, timeout="30s"), None
        except (OSError, TimeoutError, ValueError) as exc:
            raise InputError(
                "--scheduler", f"cannot reach Dask scheduler {scheduler}: {exc}"
            ) from None
    if workers < 1:
        raise InputError("--workers", "the dask backend needs at least one worker")
    # A worker killed by a stuck run takes its task down with it; retry such a task once
    # elsewhere, not three times (Dask's default), before it is reported as crashed.
    with dask.config.set({"distributed.scheduler.allowed-failures": 1}):
        cluster = LocalCluster(
            n_workers=workers,
            threads_per_worker=1,
            processes=True,
            host="127.0.0.1",
            dashboard_address=None,
            silence_logs=40,  # logging.ERROR
        )
    return Client(cluster), cluster


def run_dask(
    tasks: Sequence[Task],
    workers: int,
    timeout: float | None = None,
    scheduler: str | None = None,
) -> Iterator[tuple[Task, Outcome]]:
    """Run tasks on a Dask cluster (an existing scheduler, or a LocalCluster started here).

    Connects at once (a bad address fails here, before anything is logged); runs lazily. The
    returned stream's ``worker_versions`` says what the workers run (for the manifest).
    """
    client, cluster = _dask_client(workers, scheduler)
    return DaskStream(client, cluster, tasks, timeout)


def _worker_versions() -> dict[str, str]:
    from marsbullet.sweep.store import versions

    return versions()


class DaskStream:
    """Iterator of ``(task, outcome)`` from a Dask client, which it closes when done."""

    def __init__(self, client, cluster, tasks: Sequence[Task], timeout: float | None) -> None:
        self.worker_versions: list[dict[str, Any]] = []
        try:
            # The versions that compute the results are the workers', not the client's.
            found: dict[str, dict[str, Any]] = {}
            for vers in client.run(_worker_versions).values():
                entry = found.setdefault(repr(sorted(vers.items())), {"workers": 0, **vers})
                entry["workers"] += 1
            self.worker_versions = list(found.values())
        except Exception as exc:  # a worker without marsbullet: its runs will say so
            self.worker_versions = [{"error": f"{type(exc).__name__}: {exc}"}]
        self._stream = _dask_stream(client, cluster, tasks, timeout)

    def __iter__(self) -> Iterator[tuple[Task, Outcome]]:
        return self._stream


def _dask_stream(client, cluster, tasks: Sequence[Task], timeout: float | None):
    from distributed import as_completed

    try:
        by_key = {f"marsbullet-run-{t.key}": t for t in tasks}
        # One task per run, named by its store key; a run is retried only if its worker dies.
        futures = client.map(
            execute_task, list(tasks), timeout=timeout, key=list(by_key), pure=False
        )
        for fut in as_completed(futures):
            task = by_key[fut.key]
            try:
                outcome = fut.result()
            except Exception as exc:  # KilledWorker, a lost scheduler, ...
                name = type(exc).__name__
                status = "crashed" if name == "KilledWorker" else "error"
                outcome = _failure(task, status, f"{name}: {exc}", 0.0)
            fut.release()
            yield task, outcome
    finally:
        client.close()
        if cluster is not None:
            cluster.close()
