"""Frontier cells and how a robot picks its next target (Algorithm 1, "Explore").

A frontier cell is an unknown cell 8-adjacent to a cell the robot knows to be safe. Policies:

* ``uniform`` — the paper read literally: a uniformly random frontier cell of the whole map.
* ``nearest`` — a random one of the frontier cells fewest moves away (greedy in the usual
  robotics sense). See docs/exploration.md for which one reproduces Table I.
"""

from __future__ import annotations

from typing import Literal

import numpy as np

from marsbullet.brain.planner import Planner

FrontierPolicy = Literal["uniform", "nearest"]
_UNIFORM_TRIES = 8  # random frontier cells tried before falling back to the nearest one


def plan_to_frontier(
    planner: Planner,
    start: int,
    known: np.ndarray,
    safe: np.ndarray,
    policy: FrontierPolicy,
    rng: np.random.Generator,
) -> list[int] | None:
    """Path (start excluded) over safe cells ending on a frontier cell, or None if none is left."""
    if policy == "uniform":
        candidates = np.flatnonzero(planner.frontier(known, safe))
        if candidates.size == 0:
            return None
        for k in rng.permutation(candidates.size)[:_UNIFORM_TRIES]:
            path = planner.route_into(start, int(candidates[k]), safe)
            if path is not None:
                return path[1:]
        # every sampled frontier was unreachable (seen across an impassable band): go nearest
    # Searching over safe cells, every unknown cell the search touches borders a safe cell, i.e.
    # is a frontier cell: no need to build the frontier mask.
    path = planner.nearest(start, safe, ~known, rng)
    return None if path is None else path[1:]
