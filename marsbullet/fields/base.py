"""The interface every anomaly field model implements.

Both bodies sample the same object: the grid body at cell centres (z = sensor height), the
physics body at the field mill's real 3-D mast position and the simulation time.
"""

from __future__ import annotations

from typing import Protocol, runtime_checkable

import numpy as np


@runtime_checkable
class Field(Protocol):
    """A scalar vertical electric field E_z [V/m] over the site, in world metres and seconds.

    Points are arrays of shape (..., 3) in metres (x, y, z with z above local ground);
    ``t`` is seconds since the run started. Sign convention: the value a field mill on the
    ground reads (see the concrete model's docstring for polarity).
    """

    def value(self, points: np.ndarray, t: float = 0.0) -> np.ndarray:
        """Field at ``points`` (..., 3) -> (...) in V/m."""
        ...


@runtime_checkable
class GradientField(Field, Protocol):
    """A :class:`Field` that also knows its spatial gradient in closed form."""

    def gradient(self, points: np.ndarray, t: float = 0.0) -> np.ndarray:
        """d value / d(x, y, z) at ``points`` (..., 3) -> (..., 3) in V/m per metre."""
        ...
