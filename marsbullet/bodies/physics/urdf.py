"""The rover URDF reader, kept under its old name: the description lives in
:mod:`marsbullet.terrain.rover` (below the traversability map and this body alike)."""

from marsbullet.terrain.rover import FIELD, RoverModel, Wheel, read_rover_urdf

__all__ = ["FIELD", "RoverModel", "Wheel", "read_rover_urdf"]
