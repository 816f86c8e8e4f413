"""Running many runs: an in-memory parallel map, and resumable sweeps into a results store.

* :func:`map_runs` — run a list of :class:`RunSpec` on local processes, records in order.
* :func:`load_sweep` / :func:`run_sweep` — a sweep file (parameters × seeds for any run command)
  run on local processes or a Dask cluster into a :class:`ResultStore`, resumable after a kill;
  :func:`run_specs` — a list of :class:`RunSpec` the same way (a study drawn per seed).
* :func:`load_summary` / :func:`load_runs` — the results as pandas DataFrames.

Names are imported lazily: a worker process that only needs :mod:`marsbullet.sweep.execute`
must not pay for pyarrow, pandas and tqdm at every (re)spawn.
"""

from __future__ import annotations

import importlib
from typing import Any

_EXPORTS = {
    "map_runs": "parallel",
    "SweepResult": "runner",
    "run_sweep": "runner",
    "run_specs": "runner",
    "RunsFailed": "runner",
    "RunSpec": "spec",
    "Task": "spec",
    "run_key": "spec",
    "ResultStore": "store",
    "load_runs": "store",
    "load_summary": "store",
    "Sweep": "sweepfile",
    "load_sweep": "sweepfile",
    "parse_sweep": "sweepfile",
}

__all__ = sorted(_EXPORTS)


def __getattr__(name: str) -> Any:
    if name not in _EXPORTS:
        raise AttributeError(f"module 'marsbullet.sweep' has no attribute {name!r}")
    value = getattr(importlib.import_module(f"marsbullet.sweep.{_EXPORTS[name]}"), name)
    globals()[name] = value
    return value


def __dir__() -> list[str]:
    return __all__
