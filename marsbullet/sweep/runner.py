"""The resumable sweep runner: a sweep file in, a results store out.

``run_sweep`` checks every run of the sweep against the store (finished runs are skipped;
missing, half-written and corrupt ones are (re)done), logs the invocation in the manifest, runs
what is left on the chosen backend, commits each run as it arrives, and rebuilds the summary
table. Killing it at any point loses at most the runs in flight.
"""

from __future__ import annotations

import dataclasses
import math
import os
import sys
import time
from collections import Counter
from collections.abc import Iterator
from dataclasses import dataclass, field
from pathlib import Path

from tqdm import tqdm

from marsbullet.core.errors import InputError
from marsbullet.core.paths import MIN_FREE, writable_dir
from marsbullet.sweep.backends import BACKENDS, run_dask, run_inline, run_local
from marsbullet.sweep.execute import Outcome
from marsbullet.sweep.spec import RunSpec, Task
from marsbullet.sweep.store import (
    ResultStore,
    from_commit,
    now,
    source_changes,
    summary_row,
    versions,
)
from marsbullet.sweep.sweepfile import Sweep


@dataclass
class SweepResult:
    """What one invocation did."""

    out: Path
    total: int
    skipped: int
    redone: dict[str, int]  # state before -> count (partial, corrupt, failed)
    statuses: Counter = field(default_factory=Counter)  # of the runs done now
    elapsed_s: float = 0.0
    output_errors: list[str] = field(default_factory=list)  # finished runs missing an output

    @property
    def partial(self) -> bool:
        """Every run is kept but some output (a kept trace) could not be written."""
        return bool(self.output_errors)

    @property
    def ran(self) -> int:
        return sum(self.statuses.values())

    def line(self) -> str:
        parts = [f"{self.total} runs", f"{self.skipped} already done", f"{self.ran} run now"]
        parts += [f"{n} {s}" for s, n in sorted(self.statuses.items())]
        parts += [f"{n} {s} redone" for s, n in sorted(self.redone.items()) if n]
        if self.output_errors:
            parts.append(f"{len(self.output_errors)} traces not written")
        return f"{self.out}: " + ", ".join(parts) + f" ({self.elapsed_s:.1f} s)"


def default_workers() -> int:
    try:
        return max(1, len(os.sched_getaffinity(0)))
    except AttributeError:  # not on Linux
        return max(1, os.cpu_count() or 1)


def _check_out(out: Path) -> None:
    if out.exists() and not out.is_dir():
        raise InputError("--out", f"{out} exists and is not a directory")
    if out.is_dir() and any(out.iterdir()):
        if not (out / "manifest.jsonl").exists() and not (out / "runs").is_dir():
            raise InputError("--out", f"{out} is not empty and is not a marsbullet results store")


def run_sweep(
    sweep: Sweep,
    out: str | os.PathLike[str],
    backend: str = "local",
    workers: int | None = None,
    scheduler: str | None = None,
    timeout: float | None = None,
    retry_failed: bool = False,
    progress: bool = True,
    max_tasks_per_child: int = 100,
    keep_traces: bool = False,
) -> SweepResult:
    """Run (or resume) ``sweep`` into the store at ``out``; ``keep_traces``: every run it
    runs also writes its trace to ``out/traces/<key>.npz`` (runs already finished keep none)."""
    if backend not in BACKENDS:
        raise InputError(
            "--backend", f"unknown backend {backend!r}; choose {' or '.join(BACKENDS)}"
        )
    if scheduler and backend != "dask":
        raise InputError("--scheduler", "only the dask backend takes a scheduler address")
    if timeout is not None and not (math.isfinite(timeout) and timeout > 0):
        raise InputError("--timeout", "must be a positive number of seconds (finite)")
    if max_tasks_per_child < 1:
        raise InputError("--max-tasks-per-child", "must be at least 1")
    workers = default_workers() if workers is None else workers
    if workers < 0:
        raise InputError("--workers", "must be 0 (this process) or more")
    if workers == 0 and backend != "local":
        raise InputError("--workers", "0 (run in this process) is for the local backend only")
    timeout = timeout if timeout is not None else sweep.timeout

    if not str(out).strip():
        raise InputError("--out", "expected a folder name, got an empty string")
    root = Path(out)
    _check_out(root)
    writable_dir(root, "--out")
    if keep_traces:  # before any run: a trace folder that cannot be made would lose every trace
        writable_dir(root / "traces", "--keep-traces", MIN_FREE)
    store = ResultStore(root)
    lock = store.lock()
    try:
        return _run_locked(
            sweep,
            store,
            backend,
            workers,
            scheduler,
            timeout,
            retry_failed,
            progress,
            max_tasks_per_child,
            keep_traces,
        )
    finally:
        lock.close()


def _run_locked(
    sweep: Sweep,
    store: ResultStore,
    backend: str,
    workers: int,
    scheduler: str | None,
    timeout: float | None,
    retry_failed: bool,
    progress: bool,
    max_tasks_per_child: int,
    keep_traces: bool = False,
) -> SweepResult:
    root = store.root
    store.create()
    store.check_layout()  # a folder where the store keeps a file: refused before any run
    store.clean_temporaries()
    t0 = time.perf_counter()

    todo: list[Task] = []
    redone: Counter = Counter()
    rows: dict[str, dict] = {}  # summary rows of verified runs: the summary needs no re-read
    for task in sweep.tasks:
        state = store.state(task.key)
        if state.state == "finished" and (state.status == "ok" or not retry_failed):
            rows[task.key] = summary_row(*from_commit(state.commit))
            continue
        todo.append(task)
        if state.state != "missing":
            redone["failed" if state.state == "finished" else state.state] += 1
    result = SweepResult(root, len(sweep.tasks), len(sweep.tasks) - len(todo), dict(redone))
    run_versions = versions()
    if result.skipped:
        _warn_source_changes(store, run_versions["marsbullet_source"])
    todo = longest_first(todo, sweep.module)
    if keep_traces:  # traces are outputs, not inputs: the run keys stay the same
        todo = [dataclasses.replace(t, trace_dir=str(root / "traces")) for t in todo]

    # Connect to the backend before logging anything: a bad scheduler fails cleanly here.
    stream = _backend(backend, todo, workers, timeout, scheduler, max_tasks_per_child)
    digest = store.save_sweep_file(sweep.text)
    store.append_manifest(
        {
            "event": "start",
            "time": now(),
            "pid": os.getpid(),
            "argv": sys.argv,
            "sweep": {
                "name": sweep.name,
                "path": str(Path(sweep.path).resolve()) if sweep.path else None,
                "sha256": digest,
                "copy": f"sweeps/{digest[:16]}.toml",
                "command": sweep.command,
                "module": sweep.module,
                "runs": len(sweep.tasks),
                "seeds": list(sweep.seeds),
            },
            "options": {
                "backend": backend,
                "workers": workers,
                "scheduler": scheduler,
                "timeout": timeout,
                "retry_failed": retry_failed,
                "max_tasks_per_child": max_tasks_per_child,
            },
            "todo": len(todo),
            "worker_versions": getattr(stream, "worker_versions", None),
            "redone": dict(redone),
            "versions": run_versions,
        }
    )

    bar = tqdm(
        total=len(sweep.tasks),
        initial=result.skipped,
        desc=sweep.name,
        unit="run",
        file=sys.stderr,
        disable=not progress,
        dynamic_ncols=True,
    )
    try:
        for task, outcome in stream:
            store.write(task, outcome)
            rows[task.key] = summary_row(task, outcome)
            result.statuses[outcome.status] += 1
            if outcome.output_error:
                result.output_errors.append(outcome.output_error)
            bar.update()
            failed = result.ran - result.statuses["ok"]
            if failed:
                bar.set_postfix(failed=failed, refresh=False)
    finally:
        bar.close()
    result.elapsed_s = time.perf_counter() - t0
    store.write_summary(rows)
    store.append_manifest(
        {
            "event": "end",
            "time": now(),
            "pid": os.getpid(),
            "sweep": {"name": sweep.name, "sha256": digest},
            "statuses": dict(result.statuses),
            "output_errors": len(result.output_errors),
            "skipped": result.skipped,
            "elapsed_s": round(result.elapsed_s, 3),
        }
    )
    return result


def _warn_source_changes(store: ResultStore, current: str) -> None:
    """A store resumed on other code keeps its finished runs (a run's key is its command,
    params and seed, not the code): say so, so a change that alters results is not mixed in
    unnoticed."""
    other = source_changes(store.manifest(), current)
    if other:
        print(
            f"note: {store.root}: finished runs kept from earlier starts of this store on other "
            f"marsbullet source ({', '.join(other)}; now {current}). They are not re-run: if "
            "the change alters results, start a fresh --out.",
            file=sys.stderr,
        )


def longest_first(tasks: list[Task], module_path: str) -> list[Task]:
    """Tasks ordered by the run command's cost estimate, longest first (``cost(params)``, if
    the module has one): with the long runs started first, the workers finish together instead
    of one worker running the longest run alone at the end (LPT scheduling). Ties keep the
    sweep's order; records are keyed, so the order changes no result."""
    import importlib

    cost = getattr(importlib.import_module(module_path), "cost", None)
    if cost is None:
        return tasks
    return sorted(tasks, key=lambda t: -cost(t.params))


def _backend(
    backend: str,
    tasks: list[Task],
    workers: int,
    timeout: float | None,
    scheduler: str | None,
    max_tasks_per_child: int,
) -> Iterator[tuple[Task, Outcome]]:
    if not tasks:
        return iter(())
    if backend == "dask":
        return run_dask(tasks, workers, timeout, scheduler)
    if workers == 0:
        return run_inline(tasks, timeout)
    return run_local(tasks, workers, timeout, max_tasks_per_child)


def run_specs(
    specs: list[RunSpec],
    out: str | os.PathLike[str],
    name: str,
    workers: int = 2,
    progress: bool = True,
    timeout: float | None = None,
) -> tuple[list[dict], SweepResult]:
    """Run (or resume) exactly ``specs`` (one command) into the store at ``out``, as the sweep
    file :func:`~marsbullet.sweep.sweepfile.cases_text` writes: a study whose parameters are
    drawn per seed, resumable like any sweep. Returns the records in the order of ``specs``
    and the sweep's result; a run that did not finish ok raises :class:`RunsFailed` once the
    others are committed."""
    from marsbullet.sweep.sweepfile import cases_text, parse_sweep

    sweep = parse_sweep(cases_text(name, specs, timeout), name)
    result = run_sweep(sweep, out, workers=workers, progress=progress)
    commits = {c["key"]: c for c in ResultStore(out).commits(t.key for t in sweep.tasks)}
    bad = [t for t in sweep.tasks if commits.get(t.key, {}).get("status") != "ok"]
    if bad:
        raise RunsFailed(name, out, len(bad), len(sweep.tasks))
    return [commits[t.key]["record"] for t in sweep.tasks], result


class RunsFailed(RuntimeError):
    """Runs of a study that did not finish ok (their errors are in the store)."""

    def __init__(self, name: str, out: str | os.PathLike[str], bad: int, total: int) -> None:
        super().__init__(
            f"{name}: {bad} of {total} runs did not finish ok (errors in the store at {out}; "
            "`marsbullet report` lists them); the finished runs are kept: run again to retry"
        )
