"""Per-run metrics of an exploration mission, sampled from the brain (body-agnostic)."""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import numpy as np

from marsbullet.brain.exploration.mission import ExplorationBrain


@dataclass
class ExplorationRecorder:
    """Samples mean unique data per robot and data held by the base every ``every`` ticks."""

    every: int = 10
    unique: list[float] = field(default_factory=list)
    base: list[int] = field(default_factory=list)

    def sample(self, tick: int, brain: ExplorationBrain, force: bool = False) -> None:
        if force or tick % self.every == 0:
            self.unique.append(float(brain.ledger.unique_per_robot().mean()))
            self.base.append(brain.ledger.held_by(None))

    def record(self, brain: ExplorationBrain, steps: int) -> dict[str, Any]:
        """The run's metrics (Table I's moves per cell seen in both readings, see docs)."""
        robots = brain.robots
        moves = sum(r.moves for r in robots)
        cells_seen = int(brain.team_seen.sum())
        per_robot = float(np.mean([r.moves / max(1, int(r.knowledge.known.sum())) for r in robots]))
        transfer = sum(r.transfer_moves for r in robots)
        c = brain.counters
        return {
            "completed": brain.done,
            "stalled": brain.stalled and not brain.done,
            "steps": steps,
            "moves": moves,
            "cells_seen": cells_seen,
            "accessible_cells": brain.accessible_total,
            "moves_per_cell_total": moves / max(1, cells_seen),
            "moves_per_cell_per_robot": per_robot,
            "trips": sum(r.trips for r in robots),
            "transfer_moves": transfer,
            "transfer_share": transfer / max(1, moves),
            "exchanges": c.exchanges,
            "requests": c.requests,
            "declined_busy": c.declined_busy,
            "declined_unreachable": c.declined_unreachable,
            "aborted_meetings": c.aborted,
            "record_every": self.every,
            "mean_unique_data": self.unique,
            "base_data": self.base,
            "data_total": int(brain.ledger.values[brain.team_seen].sum()),
        }
