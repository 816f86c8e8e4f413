"""Terrain: seeded fractal noise, hazard classes, canonical and user maps.

The same noise gives the grid body its hazard map and the physics body its heightfield
(see :mod:`marsbullet.terrain.heightfield`).
"""

from marsbullet.terrain.maps import TerrainMap, generate_flat, generate_rugged, load_map

__all__ = ["TerrainMap", "generate_flat", "generate_rugged", "load_map"]
