"""One devil, one track: joining the tracks fitted in consecutive listening events.

The array fits each listening event on its own (an event is closed after ``max_event_s``), so a
devil that lives longer than an event is fitted once per event. :class:`TrackJoin` decides
whether a track of one event and a track of the next are the same devil — track continuity at
the boundary between the two events' windows — and :func:`fuse` makes the one track of both.

Same devil when, at the boundary time ``t_b``:

* the two positions agree within the fits' stated uncertainty: the squared Mahalanobis distance
  of their difference under the sum of both position covariances at ``t_b`` (each fit's
  covariance carried along its own fitted velocity) plus ``floor`` m of model error per axis
  is at most ``n_sigma``²;
* their speeds differ by at most ``speed_rel`` (relative), their headings by at most
  ``heading_deg``, their strengths by at most a factor ``strength_factor``;
* (fitted existence windows) the later track is born no more than ``max_gap_s`` after the
  earlier one dies: a devil that died in one event is not the one born in the next.

Body-agnostic and pure: sources in, sources out.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
from scipy.optimize import linear_sum_assignment

from marsbullet.brain.anomaly.sources import Source, motion_sigma

__all__ = ["TrackJoin", "fuse"]


def _transition(dt: float) -> np.ndarray:
    """The constant-velocity map of (x, y, vx, vy) over ``dt`` s."""
    a = np.eye(4)
    a[0, 2] = a[1, 3] = dt
    return a


def _state(s: Source, t: float) -> tuple[np.ndarray, np.ndarray]:
    """(x, y, vx, vy) of ``s`` at ``t`` and its covariance."""
    a = _transition(t - s.t_ref)
    return a @ np.array([s.x, s.y, s.vx, s.vy]), a @ s.cov @ a.T


def _heading_gap(a: Source, b: Source) -> float:
    return abs((a.heading_deg - b.heading_deg + 180.0) % 360.0 - 180.0)


@dataclass(frozen=True)
class TrackJoin:
    """When two tracks of consecutive events are one devil (module docstring)."""

    n_sigma: float = 3.0
    floor: float = 10.0  # m: model error the noise-only covariance leaves out
    speed_rel: float = 0.25
    heading_deg: float = 20.0
    strength_factor: float = 2.0
    max_gap_s: float = 90.0

    def distance2(self, a: Source, b: Source, t_b: float) -> float:
        """Squared Mahalanobis distance [sigma^2] of the two positions at ``t_b``, or inf if
        the tracks differ in speed, heading, strength or existence beyond the limits."""
        if not self._alike(a, b):
            return math.inf
        d = a.position(t_b) - b.position(t_b)
        c = a.position_cov(t_b) + b.position_cov(t_b) + self.floor**2 * np.eye(2)
        if not np.all(np.isfinite(c)):
            return math.inf
        return float(d @ np.linalg.solve(c, d))

    def _alike(self, a: Source, b: Source) -> bool:
        early, late = (a, b) if a.t_ref <= b.t_ref else (b, a)
        if late.t_on - early.t_off > self.max_gap_s:
            return False
        fast = max(a.speed, b.speed)
        if fast > 0 and abs(a.speed - b.speed) > self.speed_rel * fast:
            return False
        if min(a.speed, b.speed) > 0 and _heading_gap(a, b) > self.heading_deg:
            return False
        if a.strength == 0 or b.strength == 0 or a.strength * b.strength < 0:
            return False
        return abs(math.log(abs(a.strength / b.strength))) <= math.log(self.strength_factor)

    def pairs(
        self, earlier: Sequence[Source], later: Sequence[Source], t_b: float
    ) -> list[tuple[int, int]]:
        """(earlier index, later index) of the tracks that are one devil: the Hungarian
        assignment on the squared distance among the pairs within the limits."""
        if not earlier or not later:
            return []
        cost = np.array([[self.distance2(a, b, t_b) for b in later] for a in earlier])
        ok = cost <= self.n_sigma**2
        if not ok.any():
            return []
        rows, cols = linear_sum_assignment(np.where(ok, cost, 1e12))
        return [(int(i), int(j)) for i, j in zip(rows, cols, strict=True) if ok[i, j]]


def fuse(a: Source, b: Source) -> Source:
    """The one track of two fits of a devil: (x, y, vx, vy) the inverse-covariance weighted
    mean of both (carried to ``a``'s reference time; the same at any time, the motion being
    linear), strength and charge height from the fit whose charge (or strength) is better
    known, the existence window spanning both."""
    t = a.t_ref
    xa, ca = _state(a, t)
    xb, cb = _state(b, t)
    try:
        ia, ib = np.linalg.inv(ca), np.linalg.inv(cb)
        cov = np.linalg.inv(ia + ib)
        x = cov @ (ia @ xa + ib @ xb)
    except np.linalg.LinAlgError:  # a degenerate covariance: the better-known fit alone
        x, cov = (xa, ca) if np.trace(ca[:2, :2]) <= np.trace(cb[:2, :2]) else (xb, cb)
    cov = (cov + cov.T) / 2.0

    def known(s: Source) -> float:
        return s.sigma.get("charge_rel", s.sigma.get("strength_rel", math.inf))

    src = a if known(a) <= known(b) else b
    sig = {"x": float(math.sqrt(max(cov[0, 0], 0.0))), "y": float(math.sqrt(max(cov[1, 1], 0.0)))}
    sig.update(
        (k, src.sigma[k]) for k in ("strength_rel", "height_rel", "charge_rel") if k in src.sigma
    )
    vx, vy = float(x[2]), float(x[3])
    sig.update(motion_sigma(vx, vy, cov[2:, 2:]))
    return dataclasses.replace(
        a,
        x=float(x[0]),
        y=float(x[1]),
        vx=vx,
        vy=vy,
        strength=src.strength,
        height=src.height,
        cov=cov,
        sigma=sig,
        t_on=min(a.t_on, b.t_on),
        t_off=max(a.t_off, b.t_off),
    )
