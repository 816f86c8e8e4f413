"""Traversability trials: what each hazard level means for the rover, measured.

Lanes of a hand-made map cross a band of one hazard level between level-1 run-up and run-out
strips; one rover per lane follows a straight path across. A crossing succeeds when the rover
arrives within ``time_factor`` x the nominal time. Used by the tests and by
``benchmarks/bench_physics.py --hazard-table`` (the table in docs/physics.md).
"""

from __future__ import annotations

import math

import numpy as np

from marsbullet.bodies.physics.config import PhysicsConfig
from marsbullet.bodies.physics.control import ARRIVED, DRIVING, DriveLimits
from marsbullet.bodies.physics.frames import wrap_angle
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


# --- closed-form driving guards (benchmarks/bench_physics.py --guards) ----------------------
def straight_drive(config: PhysicsConfig | None = None, seconds: float = 10.0) -> float:
    """Signed error [%] of a straight drive at 0.2 m/s on flat ground against v*T (less the
    distance the acceleration ramp costs)."""
    from marsbullet.terrain.maps import generate_flat

    v = 0.2
    with PhysicsWorld(generate_flat(30, 20), config) as world:
        rover = world.add_rover((5, 10))
        world.settle(1.0)
        start = rover.pose
        rover.follow([(start.x + 100.0, start.y)])  # far ahead: cruises the whole time
        world.run(seconds)
        expected = v * seconds - v**2 / (2 * rover.limits.max_accel)
        return 100.0 * (math.dist(rover.pose.xy, start.xy) - expected) / expected


def turn_on_the_spot(config: PhysicsConfig | None = None, angle: float = math.pi / 2) -> float:
    """Error [deg] of a turn on the spot: the rover turns at 0.5 rad/s for ``angle`` and stops;
    the error is its final heading change less the heading its (rate-limited) commands
    integrate to."""
    from marsbullet.terrain.maps import generate_flat

    with PhysicsWorld(generate_flat(20, 20), config) as world:
        rover = world.add_rover((10, 10))
        world.settle(1.0)
        yaw0, commanded = rover.pose.yaw, 0.0
        dt = world.config.control_period
        rover.command(0.0, 0.5)
        for _ in range(round(angle / 0.5 / dt)):
            world.step()
            commanded += rover.drive.w * dt
        rover.stop()
        for _ in range(round(3.0 / dt)):  # the rate limiter ramps down, then the brake holds
            world.step()
            commanded += rover.drive.w * dt
        turned = wrap_angle(rover.pose.yaw - yaw0)
        return math.degrees(turned - commanded)


def parked_drift(
    terrain: TerrainMap,
    cell: tuple[int, int],
    config: PhysicsConfig | None = None,
    heightfield: HeightfieldConfig | None = None,
    seconds: float = 60.0,
) -> tuple[float, float]:
    """(drift [m], heading change [deg]) of a rover parked after driving two cells along +x
    from ``cell``: measured from 2 s after it arrived (the brake engaged) over ``seconds``."""
    with PhysicsWorld(terrain, config, seed=0, heightfield=heightfield) as world:
        rover = world.add_rover(cell)
        world.settle(1.0)
        rover.follow(world.cells_to_world([(cell[0] + 1, cell[1]), (cell[0] + 2, cell[1])]))
        world.run(120.0, until=lambda w: rover.status != DRIVING)
        if rover.status != ARRIVED:
            raise RuntimeError(f"parked-drift drive ended {rover.status} ({rover.fault})")
        world.run(2.0)
        a = rover.pose
        world.run(seconds)
        b = rover.pose
        return math.dist(a.xy, b.xy), abs(math.degrees(wrap_angle(b.yaw - a.yaw)))


def sloped_park_cell(terrain: TerrainMap, heightfield: HeightfieldConfig) -> tuple[int, int]:
    """The level-1 cell with the steepest relief whose 5 x 3 block (the drive and its margin)
    is all level 1: a parked rover there is held by its brake on the slope, not by flat ground."""
    from marsbullet.terrain.heightfield import build_heightfield

    hf = build_heightfield(terrain, heightfield)
    z = hf.cell_centre_heights
    gy, gx = np.gradient(z)
    slope = np.hypot(gx, gy)
    h, w = terrain.shape
    best, best_slope = None, -1.0
    for y in range(1, h - 1):
        for x in range(1, w - 4):
            if (terrain.hazard[y - 1 : y + 2, x - 1 : x + 4] == 1).all() and slope[
                y, x
            ] > best_slope:
                best, best_slope = (x, y), float(slope[y, x])
    if best is None:
        raise ValueError(f"{terrain.name}: no level-1 block for the parked-drift guard")
    return best
