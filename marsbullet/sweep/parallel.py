"""Parallel map of run commands over local worker processes, with a progress bar.

``map_runs`` is the single entry point experiments use to run many runs in memory (no store);
``marsbullet sweep`` adds the results store, resume and failure recording on the same machinery
(:mod:`marsbullet.sweep.backends`). Workers are spawned (never forked: PyBullet clients must be
created in the process that uses them) and recycled after ``max_tasks_per_child`` runs so memory
cannot creep.
"""

from __future__ import annotations

import sys
from collections.abc import Sequence
from typing import Any

from tqdm import tqdm

from marsbullet.sweep.backends import run_local
from marsbullet.sweep.execute import execute_raising
from marsbullet.sweep.spec import RunSpec, make_tasks

__all__ = ["RunSpec", "map_runs"]


def map_runs(
    specs: Sequence[RunSpec],
    workers: int = 1,
    progress: bool = True,
    desc: str = "runs",
    max_tasks_per_child: int = 50,
    timeout: float | None = None,
) -> list[dict[str, Any]]:
    """Run every spec and return the records in the order of ``specs``.

    ``workers=1`` runs in this process (no pickling, easiest to debug); more use spawned
    processes. Parameters are validated up front (InputError naming the field). A run that
    raises propagates its exception; with ``timeout`` (seconds) a run past it raises
    :class:`marsbullet.sweep.execute.RunTimeout`.
    """
    tasks = make_tasks(list(specs))
    bar = tqdm(total=len(tasks), desc=desc, disable=not progress, file=sys.stderr, leave=False)
    results: list[dict[str, Any] | None] = [None] * len(tasks)
    try:
        if workers <= 1:
            for k, task in enumerate(tasks):
                results[k] = execute_raising(task, timeout, hard_exit=False)
                bar.update()
        else:
            index = {id(task): k for k, task in enumerate(tasks)}
            stream = run_local(
                tasks, workers, timeout, max_tasks_per_child, fn=execute_raising, capture=False
            )
            for task, record in stream:
                results[index[id(task)]] = record
                bar.update()
    finally:
        bar.close()
    return results  # type: ignore[return-value]
