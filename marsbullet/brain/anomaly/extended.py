"""The paper's ``extended_gradients`` estimator (Algorithms 2–5), one function per algorithm.

Conventions (the paper leaves these open; see docs/anomaly.md):

* A gradient row is the paper's (x, y, dx, dy, magnitude). We store the *ascent* gradient of |E|
  (pointing towards the source); the paper negates its vector before extending, so its stored
  vector is the descent direction — both give the same line, from the cell towards the source.
* ``magnitude`` is, by default, the field |E| at the cell ("field"): then with E = S/r^2 the line
  length 5·sqrt(1/|E|) = 5 r / sqrt(S) equals r exactly when S = 25 — the property that makes
  S = 25 the matched regime (docs/anomaly.md). ``magnitude="gradient"`` uses |∇E| instead.
  The same magnitude ranks the "strongest" gradients shared between robots.
* DBSCAN (scikit-learn) on line endpoints with ``eps`` metres and ``min_samples``; the prediction
  is the centre of one cluster, chosen by ``cluster_choice``: "strongest" (default: the cluster
  whose member gradients have the largest mean magnitude — short lines from strong readings are
  the trustworthy ones; ties -> larger cluster, then lower label) or "largest" (most endpoints;
  ties -> strongest). Noise points (label -1) are never a cluster; if every endpoint is noise,
  the prediction is the mean of all endpoints.
* Strength: S_i = |E_i| r_i^2 from the ``n_recent`` most recent readings (r_i to the predicted
  source, r_i > 0), combined with a ``trim`` trimmed mean (scipy.stats.trim_mean, 20 % cut from
  each end); readings nearer than ``strength_min_distance`` (5 m) to the predicted source are
  skipped (the paper's "low magnitude" filter; see :func:`estimate_strength`).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field

import numpy as np
import sklearn
from scipy.stats import trim_mean
from sklearn.cluster import DBSCAN

from marsbullet.brain.anomaly.readings import Gradients, RobotReadings

MAGNITUDES = ("field", "gradient")
CLUSTER_CHOICES = ("strongest", "largest")


@dataclass(frozen=True)
class Prediction:
    """A predicted source: position [m] and strength (units of the estimator's model)."""

    x: float | None = None
    y: float | None = None
    strength: float | None = None
    info: dict = field(default_factory=dict, compare=False)

    @property
    def located(self) -> bool:
        return self.x is not None


def magnitude_of(g: Gradients, magnitude: str) -> np.ndarray:
    if magnitude == "field":
        return g.field
    if magnitude == "gradient":
        return g.norm
    raise ValueError(f"unknown magnitude {magnitude!r}; known: {', '.join(MAGNITUDES)}")


def aggregate_gradients(
    own: Gradients, others: Sequence[Gradients], top_n: int = 5, magnitude: str = "field"
) -> Gradients:
    """Algorithm 2: own gradients plus the ``top_n`` strongest of all other robots' gradients.

    Ties in magnitude keep the order robots are given (stable sort), so results are repeatable.
    """
    pool = Gradients.concat(list(others))
    if not len(pool) or top_n <= 0:
        return own
    order = np.argsort(-magnitude_of(pool, magnitude), kind="stable")[:top_n]
    return Gradients.concat([own, pool.take(order)])


def extended_lines(
    g: Gradients, scaling_factor: float = 5.0, magnitude: str = "field"
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Algorithm 3: lines from each anchor along the normalised gradient.

    Length ``scaling_factor * sqrt(1 / (magnitude + 1e-6))``. Returns (starts (K,2), ends (K,2),
    index (K,) of the gradient rows used); zero vectors give no line.
    """
    norm = np.linalg.norm(g.vec, axis=1) if len(g) else np.zeros(0)
    keep = np.flatnonzero(norm > 0)
    unit = g.vec[keep] / norm[keep, None]
    length = scaling_factor * np.sqrt(1.0 / (magnitude_of(g, magnitude)[keep] + 1e-6))
    starts = g.xy[keep]
    return starts, starts + unit * length[:, None], keep


def cluster_endpoints(ends: np.ndarray, eps: float, min_samples: int) -> np.ndarray:
    """Algorithm 4: DBSCAN labels of the line endpoints (-1 = noise)."""
    if len(ends) == 0:
        return np.zeros(0, dtype=int)
    # kd_tree explicitly: "auto" picks brute force for tiny inputs, whose threaded pairwise
    # reduction costs ~30 ms per call here (vs ~1 ms).
    # Our endpoints are finite float arrays and the parameters are checked by the caller, so
    # sklearn's per-call validation (about a third of the cost at this size) is skipped.
    with sklearn.config_context(assume_finite=True, skip_parameter_validation=True):
        db = DBSCAN(eps=eps, min_samples=min_samples, algorithm="kd_tree").fit(ends)
    return db.labels_


def choose_cluster(
    ends: np.ndarray, labels: np.ndarray, weights: np.ndarray, choice: str = "strongest"
) -> tuple[np.ndarray, int]:
    """The predicted source: centre (mean) of the chosen cluster; returns (centre, label).

    ``weights`` are the member magnitudes. Label -1 is returned when every point is noise
    (centre = mean of all endpoints).
    """
    if choice not in CLUSTER_CHOICES:
        raise ValueError(f"unknown cluster choice {choice!r}; known: {', '.join(CLUSTER_CHOICES)}")
    ids = [k for k in np.unique(labels) if k >= 0]
    if not ids:
        return ends.mean(axis=0), -1
    size = {k: int(np.sum(labels == k)) for k in ids}
    power = {k: float(np.mean(weights[labels == k])) for k in ids}
    if choice == "strongest":
        best = max(ids, key=lambda k: (power[k], size[k], -k))
    else:
        best = max(ids, key=lambda k: (size[k], power[k], -k))
    return ends[labels == best].mean(axis=0), int(best)


def estimate_strength(
    positions: np.ndarray,
    values: np.ndarray,
    steps: np.ndarray,
    source: np.ndarray,
    n_recent: int = 20,
    trim: float = 0.2,
    min_distance: float = 0.0,
) -> float | None:
    """Algorithm 5: trimmed mean of |E_i| r_i^2 over the ``n_recent`` most recent readings.

    Readings closer than ``min_distance`` to the predicted source are filtered out *before* the
    most recent ones are taken (the paper's "low magnitude" filter: a far reading is less
    sensitive to an error in the predicted position, and a reading inside a capped core carries
    no 1/r^2 information); if no reading is that far, every reading with r > 0 is eligible.
    ``min_distance=0`` is Algorithm 5 literally (r > 0).
    """
    if len(values) == 0:
        return None
    r_all = np.hypot(*(positions - source).T)
    ok = r_all > max(min_distance, 0.0)
    if not ok.any():
        ok = r_all > 0
    if not ok.any():
        return None
    idx = np.flatnonzero(ok)
    recent = idx[np.argsort(-steps[idx], kind="stable")[:n_recent]]
    r = r_all[recent]
    ok = np.ones(len(recent), bool)
    return float(trim_mean(np.abs(values[recent][ok]) * r[ok] ** 2, trim))


@dataclass(frozen=True)
class ExtendedGradients:
    """``extended_gradients``: Algorithms 2–5 composed (see the module docstring)."""

    scaling_factor: float = 5.0
    top_n: int = 5
    eps: float = 1.0
    min_samples: int = 2
    n_recent: int = 20
    trim: float = 0.2
    strength_min_distance: float = 5.0
    cluster_choice: str = "strongest"
    magnitude: str = "field"

    name = "extended_gradients"
    strength_model = "inverse_square"

    def predict(
        self, own: RobotReadings, others: Sequence[RobotReadings] = (), share: bool = False
    ) -> Prediction:
        """Prediction of one robot holding ``own``; ``others`` are used only when ``share``."""
        g = own.grads.gradients()
        if share:
            g = aggregate_gradients(
                g, [o.grads.gradients() for o in others], self.top_n, self.magnitude
            )
        _starts, ends, used = extended_lines(g, self.scaling_factor, self.magnitude)
        if len(ends) == 0:
            return Prediction()
        labels = cluster_endpoints(ends, self.eps, self.min_samples)
        weights = magnitude_of(g, self.magnitude)[used]
        centre, label = choose_cluster(ends, labels, weights, self.cluster_choice)
        logs = [own.log, *(o.log for o in others)] if share else [own.log]
        pos = np.concatenate([lg.positions for lg in logs])
        val = np.concatenate([lg.values for lg in logs])
        stp = np.concatenate([lg.steps for lg in logs])
        strength = estimate_strength(
            pos, val, stp, centre, self.n_recent, self.trim, self.strength_min_distance
        )
        return Prediction(
            float(centre[0]),
            float(centre[1]),
            strength,
            info={"lines": len(ends), "clusters": int(labels.max(initial=-1) + 1), "label": label},
        )
