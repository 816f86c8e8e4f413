"""Run command ``explore``: communication-constrained exploration on the grid body.

Wires terrain, the exploration brain and the grid body together, steps until every accessible
cell has been seen (or ``max_steps``), and returns the run record (metrics and time series).
"""

from __future__ import annotations

import math
from typing import Any, Literal

import numpy as np
from pydantic import Field, model_validator

from marsbullet.bodies.grid.exploration import GridExplorationBody
from marsbullet.brain.exploration.mission import ExplorationBrain, ExplorationConfig
from marsbullet.brain.planner import Planner
from marsbullet.core.config import StrictModel
from marsbullet.core.seeding import Streams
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
    metric: Literal["per_robot", "total"] = "per_robot"
    max_steps: int = Field(50_000, ge=1)
    record_every: int = Field(10, ge=1)

    @model_validator(mode="after")
    def _positive_costs(self) -> Params:
        if min(self.hazard_costs) <= 0:
            raise ValueError("hazard_costs must be positive")
        if min(self.size) < 3:
            raise ValueError("size must be at least 3x3")
        return self


def build_terrain(params: Params, streams: Streams) -> TerrainMap:
    if params.map == "random":
        w, h = params.size
        return generate_rugged(streams, width=w, height=h)
    return load_map(params.map, "map")


def run(params: Params, seed: int) -> dict[str, Any]:
    streams = Streams(seed)
    terrain = build_terrain(params, streams)
    h, w = terrain.shape
    sx, sy = terrain.start_cell()
    start = sy * w + sx
    passable = terrain.passable

    costs = np.ones(terrain.hazard.size)
    flat_hazard = terrain.hazard.reshape(-1)
    for level, c in enumerate(params.hazard_costs, start=1):
        costs[flat_hazard == level] = c
    costs[flat_hazard == IMPASSABLE] = math.inf

    config = ExplorationConfig(
        strategy=params.strategy,
        connection_time=params.connection_time,
        frontier=params.frontier,
        replan=params.replan,
    )
    cell_values = 1 + streams.rng("data_gain").integers(0, 4, size=h * w)  # 1 + randint(0, 3)
    rngs = [streams.rng("frontier", k) for k in range(params.robots)]
    accessible = Planner(passable.shape, costs).reachable(start, passable.reshape(-1))
    brain = ExplorationBrain(
        passable, costs, params.robots, start, config, cell_values, rngs, accessible
    )
    body = GridExplorationBody(
        (h, w), params.robots, start, params.sensing_radius, params.short_range, params.long_range
    )

    for k in range(params.robots):  # everyone looks around at the landing site
        brain.sense(k, body.sensed(k))
    unique_series: list[float] = []
    base_series: list[int] = []
    steps = 0
    while not brain.done and steps < params.max_steps:
        if steps % params.record_every == 0:
            unique_series.append(float(brain.ledger.unique_per_robot().mean()))
            base_series.append(brain.ledger.held_by(None))
        steps += 1
        for k in range(params.robots):
            path = brain.path(k, body.cells[k])
            if path:
                cell = path[0]
                body.move(k, cell)
                brain.entered(k, cell, body.sensed(k))
        brain.communicate(steps, body)
        unique_series.append(float(brain.ledger.unique_per_robot().mean()))
    base_series.append(brain.ledger.held_by(None))

    robots = brain.robots
    moves = sum(r.moves for r in robots)
    cells_seen = int(brain.team_seen.sum())
    known_per_robot = [int(r.knowledge.known.sum()) for r in robots]
    per_robot = float(
        np.mean([r.moves / max(1, kn) for r, kn in zip(robots, known_per_robot, strict=True)])
    )
    total = moves / max(1, cells_seen)
    return {
        "inputs": {**params.model_dump(mode="json"), "seed": seed},
        "map_name": terrain.name,
        "completed": brain.done,
        "steps": steps,
        "moves": moves,
        "cells_seen": cells_seen,
        "accessible_cells": brain.accessible_total,
        "movement_per_cell": per_robot if params.metric == "per_robot" else total,
        "moves_per_cell_total": total,
        "moves_per_cell_per_robot": per_robot,
        "trips": sum(r.trips for r in robots),
        "transfer_moves": sum(r.transfer_moves for r in robots),
        "transfer_share": sum(r.transfer_moves for r in robots) / max(1, moves),
        "exchanges": brain.counters.exchanges,
        "requests": brain.counters.requests,
        "declined_busy": brain.counters.declined_busy,
        "declined_unreachable": brain.counters.declined_unreachable,
        "aborted_meetings": brain.counters.aborted,
        "record_every": params.record_every,
        "mean_unique_data": unique_series,
        "base_data": base_series,
        "data_total": int(brain.ledger.values[brain.team_seen].sum()),
    }
