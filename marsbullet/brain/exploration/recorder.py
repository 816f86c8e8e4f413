"""Per-run metrics of an exploration mission, computed from the brain (body-agnostic).

The brain's side of recording: what a sample and the final metrics are. When they are taken is
the episode's business (:class:`marsbullet.episode.exploration.ExplorationRecorder`, a hook).
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import numpy as np

from marsbullet.brain.exploration.knowledge import units
from marsbullet.brain.exploration.mission import ExplorationBrain


def sample(brain: ExplorationBrain) -> tuple[float, int, int, int]:
    """(mean unique data per robot, data held by the base, max unique data on one robot,
    accessible cells seen by the team) right now."""
    unique, base = brain.ledger.unique_and_base()
    return (
        float(unique.mean()),
        units(base),
        units(unique.max()),
        brain.accessible_seen,  # a running count: no pass over the map per sample
    )


def moves_metrics(brain: ExplorationBrain, moves: Sequence[float]) -> dict[str, Any]:
    """Moves and Table I's moves per cell seen in both readings, from moves per robot (the
    brain's cells entered on the grid; distance / cell size on the physics body)."""
    robots = brain.robots
    cells_seen = int(brain.team_seen.sum())
    total = sum(moves)
    per_robot = [
        m / max(1, int(r.knowledge.known.sum())) for m, r in zip(moves, robots, strict=True)
    ]
    return {
        "moves": total,
        "moves_per_cell_total": total / max(1, cells_seen),
        "moves_per_cell_per_robot": float(np.mean(per_robot)),
    }


def metrics(brain: ExplorationBrain, steps: int) -> dict[str, Any]:
    """The run's metrics (Table I's moves per cell seen in both readings, see docs)."""
    robots = brain.robots
    moves = sum(r.moves for r in robots)
    cells_seen = int(brain.team_seen.sum())
    by_moves = moves_metrics(brain, [r.moves for r in robots])
    transfer = sum(r.transfer_moves for r in robots)
    stats = brain.stats()
    unreachable = brain.unreachable_cells()
    return {
        "completed": brain.done,
        "stalled": brain.stalled and not brain.done,
        "steps": steps,
        "moves": by_moves["moves"],
        "cells_seen": cells_seen,
        "accessible_cells": brain.accessible_total,
        # accessible cells the robots gave up (blocked after retries, or only behind those):
        # the same denominator for a paired grid/physics comparison (always 0 on the grid)
        "unreachable_cells": sum(unreachable.values()),
        "unreachable": unreachable,
        "moves_per_cell_total": by_moves["moves_per_cell_total"],
        "moves_per_cell_per_robot": by_moves["moves_per_cell_per_robot"],
        "trips": sum(r.trips for r in robots),
        "transfer_moves": transfer,
        "transfer_share": transfer / max(1, moves),
        "exchanges": stats["exchanges"],
        "requests": stats["requests"],
        "declined_busy": stats["declined_busy"],
        "declined_unreachable": stats["declined_unreachable"],
        "aborted_meetings": stats["aborted_meetings"],
        "data_total": int(brain.ledger.values[brain.team_seen].sum()),
    }
