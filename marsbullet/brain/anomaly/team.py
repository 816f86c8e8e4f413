"""The team of robots' brains for the anomaly mission: the per-step logic both bodies run.

A body drives the loop: for every robot ``decide`` (a neighbour offset to move to), the body
executes the moves, then ``observe`` each robot's reading where it actually is, then ``predict``.
Nothing here knows whether the move took one tick (grid) or a drive (physics).
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from marsbullet.brain.anomaly.extended import Prediction
from marsbullet.brain.anomaly.policy import GradientPolicy
from marsbullet.brain.anomaly.readings import GradientMap, RobotReadings


class AnomalyTeam:
    """``n`` robots' knowledge, one shared policy and one estimator."""

    def __init__(
        self,
        n: int,
        policy: GradientPolicy,
        estimator,
        share: bool,
        cell_size: float = 1.0,
        grad_radius: float = 2.5,
    ) -> None:
        self.policy, self.estimator, self.share = policy, estimator, share
        self.robots = [
            RobotReadings(grads=GradientMap(cell_size=cell_size, radius=grad_radius))
            for _ in range(n)
        ]

    def decide(
        self,
        robot: int,
        x: float,
        y: float,
        allowed: Sequence[tuple[int, int]],
        rng: np.random.Generator,
    ) -> tuple[int, int]:
        """Next neighbour offset for ``robot`` standing at (x, y) [m]."""
        gradient = self.robots[robot].grads.gradient_at(x, y)
        return self.policy.choose(gradient, allowed, rng)

    def gradient(self, robot: int, x: float, y: float) -> np.ndarray | None:
        """Robot ``robot``'s gradient estimate [V/m per m] at (x, y) [m], if it has one."""
        return self.robots[robot].grads.gradient_at(x, y)

    def recent_readings(self, robot: int, n: int) -> np.ndarray:
        """(<= n, 4) robot ``robot``'s last ``n`` readings as x [m], y [m], t [s], value [V/m],
        oldest first."""
        return self.robots[robot].log.last(n)

    def observe(self, robot: int, x: float, y: float, t: float, value: float, step: int) -> None:
        self.robots[robot].observe(x, y, t, value, step)

    def predict(self) -> list[Prediction]:
        """Every robot's prediction (using the others' data only when sharing)."""
        out = []
        for i, own in enumerate(self.robots):
            others = [o for j, o in enumerate(self.robots) if j != i]
            out.append(self.estimator.predict(own, others, self.share))
        return out

    @staticmethod
    def team_prediction(predictions: Sequence[Prediction]) -> Prediction:
        """The team's prediction: mean position (and mean strength) of the robots that have one.

        Unlocated (``Prediction()``) when no robot has a prediction.
        """
        located = [p for p in predictions if p.located]
        if not located:
            return Prediction()
        strengths = [p.strength for p in located if p.strength is not None]
        return Prediction(
            float(np.mean([p.x for p in located])),
            float(np.mean([p.y for p in located])),
            float(np.mean(strengths)) if strengths else None,
        )
