"""A second, principled estimator: nonlinear least squares of a source model to the readings.

Fits source position (and strength) to every reading the robot holds (all robots' readings when
sharing) with ``scipy.optimize.least_squares``. Models:

* ``inverse_square``: |E| = S / r^2 (S in V·m, the paper's law);
* ``image_charge``: |E| = E0 · H^3 / (r^2 + H^2)^{3/2} (E0 in V/m, H in m; the physical model).

With ``motion=True`` the source moves with a constant velocity (vx, vy) fitted too, positions at
reading times t_i being p + v (t_i - t_now); the prediction is the position now. Readings at or
beyond ``saturation`` (the mill's range or the field cap) are censored, not fitted. Residuals
are weighted by an assumed reading error ``sigma + rel_error·|E|`` [V/m]. Starting points: the
previous solution (warm start) and a moment estimate from the strongest reading's gradient
(for E = S/r^2, |∇E| = 2E/r, so the source is ~2E/|∇E| up the gradient), plus its mirror
image; the lowest cost wins.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field

import numpy as np
from scipy.optimize import least_squares

from marsbullet.brain.anomaly.extended import Prediction
from marsbullet.brain.anomaly.readings import Knowledge

NLS_MODELS = ("inverse_square", "image_charge")


@dataclass
class NonlinearLeastSquares:
    model: str = "inverse_square"
    motion: bool = False
    saturation: float | None = 20_000.0
    sigma: float = 5.0
    rel_error: float = 0.02
    r_min: float = 0.5
    max_range: float = 1_000.0
    _warm: dict[int, np.ndarray] = field(default_factory=dict, repr=False)

    strength_model: str = field(init=False)

    def __post_init__(self) -> None:
        if self.model not in NLS_MODELS:
            raise ValueError(f"unknown model {self.model!r}; known: {', '.join(NLS_MODELS)}")
        self.strength_model = self.model

    @property
    def name(self) -> str:
        return "nls_moving" if self.motion else "nls"

    # parameter vector: x, y, log strength, [log H], [vx, vy]
    def _unpack(self, p: np.ndarray):
        x, y, logs = p[0], p[1], p[2]
        k = 3
        h = None
        if self.model == "image_charge":
            h = np.exp(p[k])
            k += 1
        v = p[k : k + 2] if self.motion else np.zeros(2)
        return x, y, np.exp(logs), h, v

    def _forward(self, p, xy, dt):
        x, y, s, h, v = self._unpack(p)
        sx = x + v[0] * dt
        sy = y + v[1] * dt
        r2 = (xy[:, 0] - sx) ** 2 + (xy[:, 1] - sy) ** 2
        if self.model == "inverse_square":
            return s / np.maximum(r2, self.r_min**2)
        return s * h**3 / (r2 + h * h) ** 1.5

    def _start(self, x, y, s, h_guess=75.0):
        p = [x, y, np.log(max(s, 1e-9))]
        if self.model == "image_charge":
            p.append(np.log(h_guess))
        if self.motion:
            p += [0.0, 0.0]
        return np.array(p, dtype=float)

    def predict(
        self, own: Knowledge, others: Sequence[Knowledge] = (), share: bool = False
    ) -> Prediction:
        holders = [own, *others] if share else [own]
        xy = np.concatenate([k.log.positions for k in holders])
        mag = np.abs(np.concatenate([k.log.values for k in holders]))
        t = np.concatenate([k.log.times for k in holders])
        keep = np.ones(len(mag), bool) if self.saturation is None else mag < self.saturation
        n_par = 3 + (self.model == "image_charge") + 2 * self.motion
        if keep.sum() < n_par + 1:
            return Prediction()
        xy, mag, t = xy[keep], mag[keep], t[keep]
        dt = t - t.max()
        w = 1.0 / (self.sigma + self.rel_error * mag)

        def resid(p):
            return (self._forward(p, xy, dt) - mag) * w

        starts = []
        warm = self._warm.get(id(own))
        if warm is not None:
            starts.append(warm)
        starts += self._moment_starts(holders, xy, mag)
        best = None
        for p0 in starts:
            sol = least_squares(resid, p0, method="trf", x_scale="jac", max_nfev=200)
            if best is None or sol.cost < best.cost:
                best = sol
        self._warm[id(own)] = best.x
        x, y, s, h, v = self._unpack(best.x)
        if np.hypot(x - xy[:, 0].mean(), y - xy[:, 1].mean()) > self.max_range:
            return Prediction(info={"cost": float(best.cost), "diverged": True})
        info = {"cost": float(best.cost)}
        if h is not None:
            info["height"] = float(h)
        if self.motion:
            info["velocity"] = [float(v[0]), float(v[1])]
        return Prediction(float(x), float(y), float(s), info=info)

    def _moment_starts(
        self, holders: Sequence[Knowledge], xy: np.ndarray, mag: np.ndarray
    ) -> list[np.ndarray]:
        best_xy, best_e, best_g = None, -1.0, None
        for k in holders:
            g = k.grads.gradients()
            if len(g) and g.field.max() > best_e:
                i = int(np.argmax(g.field))
                best_xy, best_e, best_g = g.xy[i], float(g.field[i]), g.vec[i]
        if best_xy is None:
            i = int(np.argmax(mag))
            return [self._start(xy[i, 0] + 1.0, xy[i, 1], mag[i])]
        gn = float(np.linalg.norm(best_g))
        if gn == 0:
            return [self._start(best_xy[0] + 1.0, best_xy[1], best_e)]
        r = min(2.0 * best_e / gn, self.max_range / 10)
        u = best_g / gn
        out = []
        for sign in (1.0, -1.0):
            px, py = best_xy + sign * u * r
            s0 = best_e * r * r
            if self.model == "image_charge":
                s0 = best_e
            out.append(self._start(px, py, s0))
        return out
