"""Helpers for physics tests (imported by name): tiny hand-drawn maps with known answers."""

from __future__ import annotations

import numpy as np

from marsbullet.terrain.maps import TerrainMap


def hand_map(
    hazard: np.ndarray, elevation: np.ndarray | None = None, name: str = "hand"
) -> TerrainMap:
    """A map from a hazard array [y, x]; zero elevation unless given."""
    hazard = np.asarray(hazard, dtype=np.uint8)
    rug = (hazard.astype(float) - 1) / 4
    elev = np.zeros(hazard.shape) if elevation is None else np.asarray(elevation, float)
    return TerrainMap(hazard, rug, elev, name=name, meta={"seed": 1})
