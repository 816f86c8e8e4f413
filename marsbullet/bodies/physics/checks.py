"""Input checks that need no PyBullet (so bad input fails before PyBullet is even imported)."""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path

from marsbullet.core.assets import asset_path
from marsbullet.core.errors import InputError
from marsbullet.terrain.maps import IMPASSABLE, TerrainMap


def check_spawn(terrain: TerrainMap, cell: Sequence[int], field: str = "start") -> tuple[int, int]:
    """A spawn cell (x, y) must be on the map and passable; InputError naming ``field``."""
    try:
        x, y = (int(cell[0]), int(cell[1]))
    except (TypeError, ValueError, IndexError):
        raise InputError(field, f"expected a cell (x, y), got {cell!r}") from None
    h, w = terrain.shape
    if not (0 <= x < w and 0 <= y < h):
        raise InputError(field, f"cell ({x}, {y}) is outside the {w}x{h} map")
    if terrain.hazard[y, x] >= IMPASSABLE:
        raise InputError(field, f"cell ({x}, {y}) is impassable (hazard 5)")
    return x, y


def default_urdf() -> Path:
    return asset_path("urdf", "rover.urdf")
