"""Several static devils at once: a multi-source fit with K chosen by BIC, started from DBSCAN.

:class:`MultiSource` is an estimator (the :class:`~marsbullet.brain.anomaly.Estimator`
protocol) for a roving team's readings: it fits K = 1..``k_max`` static sources plus one offset
per field mill (:func:`marsbullet.brain.anomaly.passes.select_sources`, the fit the pass
estimator uses, without velocities), each new source started from the centres of the DBSCAN
clusters of ``extended_gradients``' line endpoints (Algorithms 3-4 over the robot's gradients,
with the team's when sharing) and from a grid about the strongest residual; the K with the
lowest BIC is reported. Every source's strength comes from the joint fit, so a reading is
explained by the sources near it and another devil's near field never enters a strength.

The prediction is the strongest source (for the per-step nearest-devil score);
``info["sources"]`` lists every source found (x, y, strength, height, standard errors).
Refits at most every ``refit_every`` calls per robot (in between, the last answer), and once per
step for the whole team when sharing (every robot then holds the same readings).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field

import numpy as np

from marsbullet.brain.anomaly.extended import (
    Prediction,
    aggregate_gradients,
    cluster_endpoints,
    extended_lines,
)
from marsbullet.brain.anomaly.passes import PassFitter, Series, admissible
from marsbullet.brain.anomaly.readings import RobotReadings


def cluster_centres(
    own: RobotReadings,
    others: Sequence[RobotReadings],
    share: bool,
    scaling_factor: float = 5.0,
    eps: float = 1.0,
    min_samples: int = 2,
    top_n: int = 5,
) -> np.ndarray:
    """(C, 2) centres of the DBSCAN clusters of extended-gradient line endpoints."""
    g = own.grads.gradients()
    if share:
        g = aggregate_gradients(g, [o.grads.gradients() for o in others], top_n)
    _s, ends, _u = extended_lines(g, scaling_factor)
    if len(ends) == 0:
        return np.zeros((0, 2))
    labels = cluster_endpoints(ends, eps, min_samples)
    return np.array([ends[labels == k].mean(axis=0) for k in np.unique(labels) if k >= 0]).reshape(
        -1, 2
    )


@dataclass
class MultiSource:
    model: str = "inverse_square"
    sigma: float = 5.0
    rel_error: float = 0.02
    saturation: float | None = 20_000.0
    k_max: int = 4
    h_guess: float = 75.0
    refit_every: int = 10
    scaling_factor: float = 5.0
    eps: float = 1.0
    min_samples: int = 2
    #: (x0, y0, x1, y1) [m]: where a devil may be (the site); sources fitted outside are
    #: dropped (None: anywhere).
    bounds: tuple[float, float, float, float] | None = None
    #: The highest charge height [m] a source may have (None: any; image charge only).
    max_height: float | None = None
    _last: dict[int, tuple[int, Prediction | None]] = field(default_factory=dict, repr=False)
    _team: tuple[int, Prediction] | None = field(default=None, repr=False)

    name = "multi"

    @property
    def strength_model(self) -> str:
        return self.model

    def fitter(self) -> PassFitter:
        return PassFitter(
            model=self.model,
            sigma=self.sigma,
            rel_error=self.rel_error,
            saturation=self.saturation,
            k_max=self.k_max,
            h_guess=self.h_guess,
            motion=False,
            bounds=self.bounds,
            max_height=self.max_height,
        )

    def predict(
        self, own: RobotReadings, others: Sequence[RobotReadings] = (), share: bool = False
    ) -> Prediction:
        holders = [own, *others] if share else [own]
        n = sum(len(h.log) for h in holders)
        if share and self._team is not None and self._team[0] == n:
            return self._team[1]  # a team-mate fitted these very readings this step
        key = -1 if share else id(own)
        count, pred = self._last.get(key, (self.refit_every, None))
        if pred is None or count + 1 >= self.refit_every:
            pred, count = self._fit(own, others, share, holders), 0
        else:
            count += 1
        self._last[key] = (count, pred)
        if share:
            self._team = (n, pred)
        return pred

    def _fit(self, own, others, share, holders) -> Prediction:
        xy = np.concatenate([h.log.positions for h in holders])
        t = np.concatenate([h.log.times for h in holders])
        v = np.concatenate([h.log.values for h in holders])
        mill = np.concatenate([np.full(len(h.log), j) for j, h in enumerate(holders)])
        if len(v) < 4 + len(holders):
            return Prediction()
        series = Series.of(xy, t, v, mill)
        centres = cluster_centres(
            own, others, share, self.scaling_factor, self.eps, self.min_samples
        )
        best = self.fitter().fit(series, t_ref=float(t.max()), candidates=centres).best
        if best is None:
            return Prediction()
        sources = sorted(
            (s for s in best.sources if admissible(s, self.bounds, self.max_height)),
            key=lambda s: -abs(s.strength),
        )
        if not sources:
            return Prediction()
        top = sources[0]
        info = {
            "k": len(sources),
            "chi2": best.chi2,
            "sources": [
                {
                    "x": s.x,
                    "y": s.y,
                    "strength": s.strength,
                    "height": s.height,
                    "sigma": dict(s.sigma),
                }
                for s in sources
            ],
        }
        return Prediction(top.x, top.y, top.strength, info=info)
