"""Running many runs: parallel execution over local processes (and, later, Dask)."""

from marsbullet.sweep.parallel import RunSpec, map_runs

__all__ = ["RunSpec", "map_runs"]
