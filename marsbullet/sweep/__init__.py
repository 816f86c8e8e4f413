"""Running many runs: an in-memory parallel map, and resumable sweeps into a results store.

* :func:`map_runs` — run a list of :class:`RunSpec` on local processes, records in order.
* :func:`load_sweep` / :func:`run_sweep` — a sweep file (parameters × seeds for any run command)
  run on local processes or a Dask cluster into a :class:`ResultStore`, resumable after a kill.
* :func:`load_summary` / :func:`load_runs` — the results as pandas DataFrames.
"""

from marsbullet.sweep.parallel import map_runs
from marsbullet.sweep.runner import SweepResult, run_sweep
from marsbullet.sweep.spec import RunSpec, Task, run_key
from marsbullet.sweep.store import ResultStore, load_runs, load_summary
from marsbullet.sweep.sweepfile import Sweep, load_sweep, parse_sweep

__all__ = [
    "ResultStore",
    "RunSpec",
    "Sweep",
    "SweepResult",
    "Task",
    "load_runs",
    "load_summary",
    "load_sweep",
    "map_runs",
    "parse_sweep",
    "run_key",
    "run_sweep",
]
