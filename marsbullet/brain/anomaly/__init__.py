"""Dust-devil characterisation brain (paper Section III-B), written once for both bodies.

Pieces take readings (position [m], value [V/m], time [s]) and return decisions or predictions;
none of them knows which body produced the readings.

* :class:`AnomalyTeam` — the per-step decide / observe / predict loop both bodies drive;
* :class:`RobotReadings` — one robot's :class:`ReadingLog` and :class:`GradientMap`;
* :class:`GradientPolicy` — 20 % random move, else up the gradient with a ±45° deviation;
* :class:`ExtendedGradients` — the paper's estimator (Algorithms 2–5);
* :class:`NonlinearLeastSquares` — a model-fitting estimator for comparison;
* :func:`make_estimator` — estimators by name.
"""

from __future__ import annotations

from typing import Any, Protocol

from marsbullet.brain.anomaly.extended import (
    ExtendedGradients,
    Prediction,
    aggregate_gradients,
    choose_cluster,
    cluster_endpoints,
    estimate_strength,
    extended_lines,
)
from marsbullet.brain.anomaly.nls import NonlinearLeastSquares
from marsbullet.brain.anomaly.policy import NEIGHBOURS, GradientPolicy
from marsbullet.brain.anomaly.readings import (
    GradientMap,
    Gradients,
    ReadingLog,
    RobotReadings,
    plane_gradient,
)
from marsbullet.brain.anomaly.team import AnomalyTeam

ESTIMATORS = ("extended_gradients", "nls", "nls_moving")


class Estimator(Protocol):
    name: str
    strength_model: str

    def predict(self, own: RobotReadings, others: Any = (), share: bool = False) -> Prediction: ...


def make_estimator(name: str, **options: Any) -> Estimator:
    """Estimator ``name`` (one of :data:`ESTIMATORS`) with keyword ``options``.

    NLS estimators keep a warm start per robot: make a fresh one per run.
    """
    if name == "extended_gradients":
        return ExtendedGradients(**options)
    if name == "nls":
        return NonlinearLeastSquares(**options)
    if name == "nls_moving":
        return NonlinearLeastSquares(motion=True, **options)
    raise ValueError(f"unknown estimator {name!r}; known: {', '.join(ESTIMATORS)}")


__all__ = [
    "ESTIMATORS",
    "NEIGHBOURS",
    "AnomalyTeam",
    "Estimator",
    "ExtendedGradients",
    "GradientMap",
    "GradientPolicy",
    "Gradients",
    "NonlinearLeastSquares",
    "Prediction",
    "ReadingLog",
    "RobotReadings",
    "aggregate_gradients",
    "choose_cluster",
    "cluster_endpoints",
    "estimate_strength",
    "extended_lines",
    "make_estimator",
    "plane_gradient",
]
