"""Run command ``explore``: communication-constrained exploration on the grid body.

Wires terrain, the exploration brain and a body (grid or physics) together, runs the one episode
loop until every accessible cell has been seen (or ``max_steps``), and returns the run record
(``command``, ``seed``, ``params``, metrics, ``series``, ``events``; wall clock under ``timing``).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import Any, Literal

import numpy as np
from pydantic import Field, model_validator

from marsbullet.bodies.grid.exploration import GridExplorationBody
from marsbullet.brain.exploration.mission import ExplorationBrain, ExplorationConfig
from marsbullet.brain.planner import Planner
from marsbullet.core.config import StrictModel
from marsbullet.core.seeding import Streams
from marsbullet.episode import Hook, run_episode
from marsbullet.episode.exploration import ExplorationEpisode, ExplorationRecorder
from marsbullet.episode.hooks import EventLog
from marsbullet.terrain.maps import IMPASSABLE, TerrainMap, generate_rugged, load_map

# The paper compares a minimum and a maximum connectionTime without giving values. These two
# bracket the calibrated Table I setting (docs/exploration.md): at 400 the base station's moves per
# cell seen match Table I within 0.07 for 1-5 robots.
CONNECTION_TIMES = {"min": 100.0, "max": 400.0}


class Params(StrictModel):
    """Inputs of one exploration run (seed excluded). Cells and ticks; see docs/exploration.md."""

    map: str = "rugged"  # rugged | flat | random | path to .npz/.npy/.png
    size: tuple[int, int] = (100, 100)  # W, H for map="random"
    strategy: Literal["base", "rendezvous", "none"] = "rendezvous"
    robots: int = Field(3, ge=1, le=10)
    connection_time: float = Field(400.0, ge=0)  # data units; see CONNECTION_TIMES
    sensing_radius: float = Field(3.0, gt=0, le=20)  # cells, Euclidean; calibrated
    frontier: Literal["uniform", "nearest"] = "nearest"
    replan: Literal["on_known", "trip"] = "on_known"
    short_range: float = Field(2.0, ge=0)  # cells; 2 cells = 200 m at the paper's 100 m cells
    long_range: float = Field(math.inf, gt=0)  # cells; the paper assumes requests always arrive
    hazard_costs: tuple[float, float, float, float] = (1.0, 1.0, 1.0, 1.0)  # A* cost, levels 1-4
    # A* cost per level 1-4 on the physics body; None: from the measured traversability
    # (marsbullet.bodies.physics.traversability). The grid body uses ``hazard_costs``.
    physics_hazard_costs: tuple[float, float, float, float] | None = None
    metric: Literal["per_robot", "total"] = "per_robot"
    # The body that executes the brain: the paper's grid, or PyBullet rovers (same decisions).
    body: Literal["grid", "physics"] = "grid"
    cell_size: float = Field(2.0, gt=0, le=100)  # [m] physics cell (docs/physics.md)
    line_of_sight: bool = False  # physics: sense only cells in line of sight over the terrain
    max_steps: int = Field(50_000, ge=1)
    record_every: int = Field(10, ge=1)

    @model_validator(mode="after")
    def _positive_costs(self) -> Params:
        if min(self.hazard_costs) <= 0 or min(self.physics_hazard_costs or (1.0,)) <= 0:
            raise ValueError("hazard_costs must be positive")
        if min(self.size) < 3:
            raise ValueError("size must be at least 3x3")
        return self


def build_terrain(params: Params, streams: Streams) -> TerrainMap:
    if params.map == "random":
        w, h = params.size
        return generate_rugged(streams, width=w, height=h)
    return load_map(params.map, "map")


def run(params: Params, seed: int, hooks: Sequence[Hook] = ()) -> dict[str, Any]:
    streams = Streams(seed)
    terrain = build_terrain(params, streams)
    h, w = terrain.shape
    sx, sy = terrain.start_cell()
    start = sy * w + sx
    passable = terrain.passable

    costs = np.ones(terrain.hazard.size)
    flat_hazard = terrain.hazard.reshape(-1)
    for level, c in enumerate(_hazard_costs(params), start=1):
        costs[flat_hazard == level] = c
    costs[flat_hazard == IMPASSABLE] = math.inf

    config = ExplorationConfig(
        strategy=params.strategy,
        connection_time=params.connection_time,
        frontier=params.frontier,
        replan=params.replan,
        meeting_pair=params.body == "physics",  # a rover fills a cell: meet on two cells
    )
    cell_values = 1 + streams.rng("data_gain").integers(0, 4, size=h * w)  # 1 + randint(0, 3)
    rngs = [streams.rng("frontier", k) for k in range(params.robots)]
    accessible = Planner(passable.shape, costs).reachable(start, passable.reshape(-1))
    brain = ExplorationBrain(
        passable, costs, params.robots, start, config, cell_values, rngs, accessible
    )
    if params.body == "grid":
        body = GridExplorationBody(
            (h, w),
            params.robots,
            start,
            params.sensing_radius,
            params.short_range,
            _finite_or_none(params.long_range),
        )
        record = _run_episode(params, brain, body, hooks)
    else:
        record = _run_physics(params, terrain, brain, hooks, seed)
    metric = "moves_per_cell_per_robot" if params.metric == "per_robot" else "moves_per_cell_total"
    return {
        "command": "explore",
        "seed": seed,
        "params": params.model_dump(mode="json"),
        "map_name": terrain.name,
        "movement_per_cell": record[metric],
        **record,
    }


def _hazard_costs(params: Params) -> tuple[float, ...]:
    """Planner cost per hazard level 1-4 for the body that runs: on the grid a move is a tick
    whatever the level; on the physics body, the measured expected time per cell."""
    if params.body == "grid":
        return params.hazard_costs
    if params.physics_hazard_costs is not None:
        return params.physics_hazard_costs
    from marsbullet.bodies.physics.traversability import hazard_costs

    return hazard_costs()


def _finite_or_none(value: float | None) -> float | None:
    return None if value is None or not math.isfinite(value) else value


def _run_episode(params: Params, brain, body, hooks: Sequence[Hook]) -> dict[str, Any]:
    """The one loop, with the recorder and the event log as hooks."""
    episode = ExplorationEpisode(brain, body)
    recorder = ExplorationRecorder(params.record_every)
    events = EventLog()
    run_episode(episode, [recorder, events, *hooks], max_ticks=params.max_steps)
    record = recorder.record(episode)
    record["events"] = events.to_json()
    return record


def _run_physics(params, terrain, brain, hooks, seed) -> dict[str, Any]:
    """The same brain on PyBullet rovers (imports PyBullet only when asked for)."""
    import time

    from marsbullet.bodies.physics.control import TIPPED
    from marsbullet.bodies.physics.exploration import PhysicsExplorationBody
    from marsbullet.bodies.physics.world import PhysicsWorld
    from marsbullet.terrain.heightfield import HeightfieldConfig

    t0 = time.perf_counter()
    with PhysicsWorld(
        terrain, seed=seed, heightfield=HeightfieldConfig(cell_size=params.cell_size)
    ) as world:
        body = PhysicsExplorationBody(
            world,
            params.robots,
            terrain.start_cell(),
            params.sensing_radius,
            params.short_range,
            _finite_or_none(params.long_range),
            params.line_of_sight,
        )
        record = _run_episode(params, brain, body, hooks)
        stats = brain.stats()
        record.update(
            {
                "sim_time": round(world.time, 3),
                "tipped": sum(r.status == TIPPED for r in body.rovers),
                "blocked_events": stats["blocked_events"],
                "yielded_events": stats["yielded_events"],
                "lost_unique_data": brain.lost_unique_data(),
                "distance_driven": round(sum(r.distance for r in body.rovers), 3),
                "timing": {"wall_s": round(time.perf_counter() - t0, 3)},
            }
        )
    return record
