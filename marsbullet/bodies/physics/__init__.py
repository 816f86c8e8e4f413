"""The physics body: PyBullet heightfield world, differential-drive rovers, sensors, radios.

Public API (see docs/physics.md)::

    world = PhysicsWorld(terrain, PhysicsConfig(), seed)
    rover = world.add_rover(cell_xy)
    rover.follow(world.cells_to_world(path_cells))
    world.step()                      # one control period
    rover.status, rover.pose          # driving | arrived | stuck | tipped | idle
    world.cells_in_view(rover, radius_cells, line_of_sight=True)
    world.link_up(a, b, SHORT_RANGE)
    world.close()                     # or use the world as a context manager

``PhysicsWorld`` is imported lazily: importing this package (e.g. for input checks) does not
import PyBullet; creating a world does.
"""

from marsbullet.bodies.physics.config import MARS_GRAVITY, PhysicsConfig
from marsbullet.bodies.physics.control import (
    ARRIVED,
    DRIVING,
    FELL,
    IDLE,
    STATUSES,
    STUCK,
    TIPPED,
    DriveLimits,
    FollowerGains,
    RoverStatus,
)
from marsbullet.bodies.physics.frames import Pose
from marsbullet.bodies.physics.radio import LONG_RANGE, SHORT_RANGE, RadioSpec, Transfer
from marsbullet.bodies.physics.rover import Rover, Station
from marsbullet.bodies.physics.sensors import MillSensor, MillSpec, OdometryNoise, Reading
from marsbullet.bodies.physics.urdf import RoverModel, read_rover_urdf

__all__ = [
    "ARRIVED",
    "DRIVING",
    "FELL",
    "IDLE",
    "LONG_RANGE",
    "MARS_GRAVITY",
    "SHORT_RANGE",
    "STATUSES",
    "STUCK",
    "TIPPED",
    "DriveLimits",
    "FollowerGains",
    "MillSensor",
    "MillSpec",
    "OdometryNoise",
    "PhysicsConfig",
    "PhysicsWorld",
    "Pose",
    "RadioSpec",
    "Reading",
    "Rover",
    "RoverModel",
    "RoverStatus",
    "Station",
    "Transfer",
    "read_rover_urdf",
]


def __getattr__(name: str):
    if name == "PhysicsWorld":
        from marsbullet.bodies.physics.world import PhysicsWorld

        return PhysicsWorld
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
