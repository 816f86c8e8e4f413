"""Parallel map of run commands over local worker processes, with a progress bar.

``map_runs`` is the single entry point experiments use to run many runs; the sweep runner
(``marsbullet sweep``) builds on it. Workers are spawned (never forked: PyBullet clients must be
created in the process that uses them) and recycled after ``max_tasks_per_child`` runs so memory
cannot creep.
"""

from __future__ import annotations

import multiprocessing as mp
import sys
from collections.abc import Sequence
from concurrent.futures import ProcessPoolExecutor, as_completed
from dataclasses import dataclass, field
from typing import Any

from tqdm import tqdm

from marsbullet.runs import run_by_name


@dataclass(frozen=True)
class RunSpec:
    """One run: a registered command, its parameters and its seed."""

    command: str
    params: dict[str, Any] = field(default_factory=dict)
    seed: int = 0


def _execute(spec: RunSpec) -> dict[str, Any]:
    return run_by_name(spec.command, spec.params, spec.seed)


def map_runs(
    specs: Sequence[RunSpec],
    workers: int = 1,
    progress: bool = True,
    desc: str = "runs",
    max_tasks_per_child: int = 50,
) -> list[dict[str, Any]]:
    """Run every spec and return the records in the order of ``specs``.

    ``workers=1`` runs in this process (no pickling, easiest to debug); more use spawned
    processes. A run that raises propagates its exception.
    """
    bar = tqdm(total=len(specs), desc=desc, disable=not progress, file=sys.stderr, leave=False)
    results: list[dict[str, Any] | None] = [None] * len(specs)
    try:
        if workers <= 1:
            for k, spec in enumerate(specs):
                results[k] = _execute(spec)
                bar.update()
        else:
            ctx = mp.get_context("spawn")
            with ProcessPoolExecutor(
                max_workers=workers, mp_context=ctx, max_tasks_per_child=max_tasks_per_child
            ) as pool:
                futures = {pool.submit(_execute, spec): k for k, spec in enumerate(specs)}
                for fut in as_completed(futures):
                    results[futures[fut]] = fut.result()
                    bar.update()
    finally:
        bar.close()
    return results  # type: ignore[return-value]
