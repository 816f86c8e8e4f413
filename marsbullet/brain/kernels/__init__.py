"""The planner's hot kernels (BFS, frontier, sensing bookkeeping) in two interchangeable backends.

* ``"numba"`` — :mod:`.compiled`, numba-compiled loops: microseconds per plan. The grid body
  runs tens of thousands of ticks a second and uses it.
* ``"numpy"`` — :mod:`.vectorised`, numpy, a BFS level at a time: ~0.1-1 ms per plan, but the
  process never loads numba and its LLVM (~110 MB of RSS). Physics runs use it: they plan a few
  thousand times during minutes of ``stepSimulation``.

Both return exactly the same values (same paths, tie-breaks and visit orders), so a run record
does not depend on the backend. The brain takes the backend as a parameter and stays
body-free; which body uses which is decided in one place, ``missions.exploration.KERNELS``.
A backend module is imported on first :func:`load`, so numba is only imported where
``"numba"`` is asked for.
"""

from __future__ import annotations

import importlib
from types import ModuleType
from typing import Literal

Backend = Literal["numba", "numpy"]
BACKENDS: tuple[Backend, ...] = ("numba", "numpy")
_MODULES = {"numba": "compiled", "numpy": "vectorised"}


def load(backend: Backend) -> ModuleType:
    """The kernel module of ``backend`` (imported on first use)."""
    if backend not in _MODULES:
        raise ValueError(f"unknown kernel backend {backend!r}: one of {', '.join(BACKENDS)}")
    return importlib.import_module(f"{__name__}.{_MODULES[backend]}")
