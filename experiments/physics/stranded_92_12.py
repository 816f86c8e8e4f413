"""Why the lone base-station rover strands at cell (92, 12) of the canonical rugged map.

    python experiments/physics/stranded_92_12.py

Drives one rover (physics defaults, full fidelity) on the canonical map at the exploration
heightfield (2 m cells) from two poses inside cell (92, 12), as the lone run's trace had them
(seed 0, ~30,400 s of sim time; docs/studies/physics.md, "Checks of the redesigned rovers"):

* ``parked``: where the rover stood after each recovery, (184.45, 25.0) m, heading 42 deg,
  driving north-east to (93, 13)'s centre, the way the brain's re-plans sent it;
* ``inbound``: on the track it came in by, (184.0, 25.37) m, heading 21 deg, driving back out
  along it to (186.0, 26.6) m.

Prints per drive the status, the peak tilt, and where each support touched the ground when the
rover stopped or arrived (the caster's and wheels' contact points and the contact normal's z).
"""

from __future__ import annotations

import math

import numpy as np

from marsbullet.bodies.physics.config import PhysicsConfig
from marsbullet.bodies.physics.frames import yaw_quat
from marsbullet.bodies.physics.world import PhysicsWorld
from marsbullet.terrain.heightfield import HeightfieldConfig
from marsbullet.terrain.maps import load_map

DRIVES = {
    "parked": ((184.45, 25.0), 42.0, (187.0, 27.0)),
    "inbound": ((184.0, 25.37), 21.0, (186.0, 26.6)),
}


def drive(
    start: tuple[float, float], heading_deg: float, goal: tuple[float, float]
) -> dict[str, object]:
    """One rover from ``start`` (heading in degrees) to ``goal``, at most 40 s of sim time."""
    config = PhysicsConfig(fidelity="full")
    heights = HeightfieldConfig(cell_size=2.0)
    with PhysicsWorld(load_map("rugged"), config, seed=0, heightfield=heights) as world:
        rover = world.add_rover((92, 12))
        c = world.client
        z = float(world.ground_height(np.array(start))) + 0.15
        c.resetBasePositionAndOrientation(
            rover.body, (*start, z), yaw_quat(math.radians(heading_deg))
        )
        world.settle(1.0)
        names = {-1: "base"}
        names.update(
            {
                i: c.getJointInfo(rover.body, i)[12].decode()
                for i in range(c.getNumJoints(rover.body))
            }
        )
        rover.follow([goal])
        peak = 0.0
        for _ in range(round(40.0 / config.control_period)):
            world.step()
            peak = max(peak, rover.pose.tilt)
            if rover.status != "driving":
                break
        contacts = sorted(
            {
                (
                    names[cp[3]],
                    round(cp[6][0], 2),
                    round(cp[6][1], 2),
                    round(cp[6][2], 2),
                    round(cp[7][2], 2),
                )
                for cp in c.getContactPoints(rover.body, world.terrain_body)
            }
        )
        p = rover.pose
        return {
            "status": str(rover.status),
            "fault": rover.fault,
            "end": (round(p.x, 2), round(p.y, 2)),
            "tilt_end_deg": round(math.degrees(p.tilt), 1),
            "peak_tilt_deg": round(math.degrees(peak), 1),
            "contacts (link, x, y, z, normal z)": contacts,
        }


def main() -> None:
    for name, (start, heading, goal) in DRIVES.items():
        print(name, drive(start, heading, goal))


if __name__ == "__main__":
    main()
