"""Traversability trials: what each hazard level means for the rover, measured.

Lanes of a hand-made map cross a band of one hazard level between level-1 run-up and run-out
strips; one rover per lane follows a straight path across. A crossing succeeds when the rover
arrives within ``time_factor`` x the nominal time. Used by the tests and by
``benchmarks/bench_physics.py --hazard-table`` (the table in docs/physics.md).
"""

from __future__ import annotations

import numpy as np

from marsbullet.bodies.physics.config import PhysicsConfig
from marsbullet.bodies.physics.control import ARRIVED, DRIVING, DriveLimits
from marsbullet.bodies.physics.world import PhysicsWorld
from marsbullet.terrain.heightfield import HeightfieldConfig
from marsbullet.terrain.maps import TerrainMap

RUN_UP = 6  # [cells] level-1 strip before and after the band
LANE = 4  # [cells] lane pitch


def lane_map(level: int, lanes: int, band: int, seed: int) -> TerrainMap:
    width = 2 * RUN_UP + band
    hazard = np.ones((lanes * LANE, width), np.uint8)
    hazard[:, RUN_UP : RUN_UP + band] = level
    zeros = np.zeros(hazard.shape)
    return TerrainMap(hazard, zeros, zeros.copy(), name=f"lanes-{level}", meta={"seed": seed})


def hazard_trials(
    level: int,
    lanes: int = 5,
    band: int = 12,
    seed: int = 0,
    urdf: str | None = None,
    config: PhysicsConfig | None = None,
    heightfield: HeightfieldConfig | None = None,
    time_factor: float = 3.0,
) -> dict:
    """Cross a ``band``-cell strip of hazard ``level`` in ``lanes`` lanes; return the stats."""
    terrain = lane_map(level, lanes, band, seed)
    limits = DriveLimits()
    with PhysicsWorld(terrain, config, seed=seed, heightfield=heightfield) as world:
        rovers = []
        for k in range(lanes):
            y = k * LANE + LANE // 2
            rover = world.add_rover((1, y), urdf=urdf, limits=limits)
            goal = world.frame.cell_to_world((terrain.shape[1] - 2, y))
            rovers.append((rover, goal))
        world.settle(1.0)
        t0 = world.time
        for rover, goal in rovers:
            rover.follow([goal])
        length = float(rovers[0][1][0] - rovers[0][0].pose.x)
        limit = time_factor * length / limits.max_speed
        done_at: dict[int, float] = {}
        tilt_max = [0.0] * len(rovers)

        def all_done(w: PhysicsWorld) -> bool:
            for i, (r, _) in enumerate(rovers):
                tilt_max[i] = max(tilt_max[i], r.pose.tilt)
                if i not in done_at and r.status != DRIVING:
                    done_at[i] = w.time - t0
            return len(done_at) == len(rovers)

        world.run(limit, until=all_done)
        ok = [r.status == ARRIVED for r, _ in rovers]
        times = [done_at[i] for i, good in enumerate(ok) if good]
        band_x = (RUN_UP + band) * world.frame.cell_size
        return {
            "level": level,
            "trials": lanes,
            "success_rate": float(np.mean(ok)),
            "mean_speed": float(length / np.mean(times)) if times else 0.0,  # [m/s]
            # ride roughness: the largest chassis tilt on the way, averaged over lanes
            "mean_peak_tilt_deg": float(np.degrees(np.mean(tilt_max))),
            "statuses": [r.status for r, _ in rovers],
            "max_x_reached": [round(r.pose.x, 3) for r, _ in rovers],
            "band_end_x": band_x,
        }
