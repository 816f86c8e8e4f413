"""A second, principled estimator: nonlinear least squares of a source model to the readings.

Fits the source's position and strength to every reading the robot holds (every robot's
readings when sharing) with ``scipy.optimize.least_squares``. Models of the devil's field:

* ``inverse_square``: E = S / r^2 (S in V·m, the paper's law);
* ``image_charge``: E = E0 · H^3 / (r^2 + H^2)^{3/2} (E0 in V/m, H in m; the physical model).

Readings are put in the devil's polarity (the sign of the largest |reading|). With
``fit_offset`` each field mill (each robot whose readings are used) gets its own constant offset
[V/m], the dominant field-mill error (docs/anomaly.md); a mount gain is not identifiable from
strength and is left alone. With ``motion=True`` the source moves with a constant velocity
(vx, vy), fitted too: its position at reading time t_i is p + v (t_i - t_now), and the
prediction is the position now. Readings at or beyond ``saturation`` (the mill's range or the
field cap) are censored, not fitted. Residuals are weighted by an assumed reading error
``sigma + rel_error·|E|`` [V/m].

Starting points: the previous solution of the same robot (warm start); if its reduced
chi-square exceeds ``accept_chi2`` (at most every ``restart_every`` calls), also a moment
estimate from the strongest gradient (for E = S/r^2, |∇E| = 2E/r, so the source is ~2E/|∇E| up
the gradient), its mirror image, and a point next to the strongest reading of the two mills
that saw the most; the lowest cost wins. Parameters are boxed (position within ``max_range``
of the readings); a solution pinned at the box edge is reported as no prediction. Keeps
per-robot state: make one estimator per run.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field

import numpy as np
from scipy.optimize import least_squares

from marsbullet.brain.anomaly.extended import Prediction
from marsbullet.brain.anomaly.readings import RobotReadings

NLS_MODELS = ("inverse_square", "image_charge")


@dataclass
class NonlinearLeastSquares:
    model: str = "inverse_square"
    motion: bool = False
    fit_offset: bool = True
    saturation: float | None = 20_000.0
    sigma: float = 5.0
    rel_error: float = 0.02
    r_min: float = 0.5
    max_range: float = 1_000.0
    accept_chi2: float = 4.0
    h_guess: float = 75.0
    restart_every: int = 5
    _warm: dict[int, np.ndarray] = field(default_factory=dict, repr=False)
    _since_restart: dict[int, int] = field(default_factory=dict, repr=False)

    strength_model: str = field(init=False)

    def __post_init__(self) -> None:
        if self.model not in NLS_MODELS:
            raise ValueError(f"unknown model {self.model!r}; known: {', '.join(NLS_MODELS)}")
        self.strength_model = self.model

    @property
    def name(self) -> str:
        return "nls_moving" if self.motion else "nls"

    # parameter vector: x, y, log strength, [log H], [vx, vy], [one offset per mill]
    def _n_source(self) -> int:
        return 3 + (self.model == "image_charge") + 2 * self.motion

    def _forward(self, p: np.ndarray, xy: np.ndarray, dt: np.ndarray, mill: np.ndarray):
        s = np.exp(p[2])
        k = 3
        if self.model == "image_charge":
            h = np.exp(p[k])
            k += 1
        sx, sy = p[0], p[1]
        if self.motion:
            sx = sx + p[k] * dt
            sy = sy + p[k + 1] * dt
            k += 2
        r2 = (xy[:, 0] - sx) ** 2 + (xy[:, 1] - sy) ** 2
        if self.model == "inverse_square":
            e = s / np.maximum(r2, self.r_min**2)
        else:
            e = s * h**3 / (r2 + h * h) ** 1.5
        if self.fit_offset:
            e = e + p[k:][mill]
        return e

    def _start(self, x: float, y: float, s: float, n_mills: int) -> np.ndarray:
        p = [x, y, np.log(max(s, 1e-9))]
        if self.model == "image_charge":
            p.append(np.log(self.h_guess))
        if self.motion:
            p += [0.0, 0.0]
        if self.fit_offset:
            p += [0.0] * n_mills
        return np.array(p, dtype=float)

    def predict(
        self, own: RobotReadings, others: Sequence[RobotReadings] = (), share: bool = False
    ) -> Prediction:
        holders = [own, *others] if share else [own]
        xy = np.concatenate([k.log.positions for k in holders])
        val = np.concatenate([k.log.values for k in holders])
        t = np.concatenate([k.log.times for k in holders])
        mill = np.concatenate([np.full(len(k.log), j) for j, k in enumerate(holders)])
        keep = np.ones(len(val), bool) if self.saturation is None else np.abs(val) < self.saturation
        n_par = self._n_source() + (len(holders) if self.fit_offset else 0)
        if keep.sum() < n_par + 1 or len(val) == 0:
            return Prediction()
        polarity = 1.0 if val[np.argmax(np.abs(val))] >= 0 else -1.0
        xy, y, t, mill = xy[keep], polarity * val[keep], t[keep], mill[keep]
        dt = t - t.max()
        w = 1.0 / (self.sigma + self.rel_error * np.abs(y))

        def resid(p):
            return (self._forward(p, xy, dt, mill) - y) * w

        lo, hi = self._bounds(xy, len(holders))

        def solve(p0):
            p0 = np.clip(p0, lo + 1e-9, hi - 1e-9)
            return least_squares(
                resid, p0, bounds=(lo, hi), method="trf", x_scale="jac", max_nfev=200
            )

        key = id(own)
        best = None
        warm = self._warm.get(key)
        if warm is not None and len(warm) == n_par:
            best = solve(warm)
        # Fresh starts only when the warm start does not explain the readings, and then at most
        # every ``restart_every`` calls: a model that cannot fit (a moving or second devil for
        # a static single-source model) would otherwise restart every step.
        since = self._since_restart.get(key, self.restart_every)
        if best is None or (
            2.0 * best.cost / len(y) > self.accept_chi2 and since >= self.restart_every
        ):
            self._since_restart[key] = 0
            for p0 in self._moment_starts(holders, xy, y, mill, len(holders)):
                sol = solve(p0)
                if best is None or sol.cost < best.cost:
                    best = sol
        else:
            self._since_restart[key] = since + 1
        self._warm[id(own)] = best.x
        x0, y0, s = float(best.x[0]), float(best.x[1]), float(np.exp(best.x[2]))
        info: dict = {"cost": float(best.cost), "chi2": float(2.0 * best.cost / len(y))}
        k = 3
        if self.model == "image_charge":
            info["height"] = float(np.exp(best.x[k]))
            k += 1
        if self.motion:
            info["velocity"] = [float(best.x[k]), float(best.x[k + 1])]
            k += 2
        if self.fit_offset:
            info["offsets"] = [float(o) * polarity for o in best.x[k:]]
        if np.hypot(x0 - xy[:, 0].mean(), y0 - xy[:, 1].mean()) >= 0.999 * self.max_range:
            return Prediction(info={**info, "diverged": True})  # pinned at the box edge
        return Prediction(x0, y0, polarity * s, info=info)

    def _bounds(self, xy: np.ndarray, n_mills: int) -> tuple[np.ndarray, np.ndarray]:
        """Box for the parameters: position within ``max_range`` of the readings, sane logs."""
        cx, cy = xy.mean(axis=0)
        lo = [cx - self.max_range, cy - self.max_range, -30.0]
        hi = [cx + self.max_range, cy + self.max_range, 40.0]
        if self.model == "image_charge":
            lo.append(0.0)  # H in [1 m, ~1.1 km]
            hi.append(7.0)
        if self.motion:
            lo += [-50.0, -50.0]  # m/s; Mars devils reach ~21 m/s
            hi += [50.0, 50.0]
        if self.fit_offset:
            lo += [-np.inf] * n_mills
            hi += [np.inf] * n_mills
        return np.array(lo), np.array(hi)

    def _moment_starts(
        self,
        holders: Sequence[RobotReadings],
        xy: np.ndarray,
        y: np.ndarray,
        mill: np.ndarray,
        n_mills: int,
    ) -> list[np.ndarray]:
        best_xy, best_e, best_g = None, -1.0, None
        for k in holders:
            g = k.grads.gradients()
            if len(g) and g.field.max() > best_e:
                i = int(np.argmax(g.field))
                best_xy, best_e, best_g = g.xy[i], float(g.field[i]), g.vec[i]
        gn = 0.0 if best_g is None else float(np.linalg.norm(best_g))
        if best_xy is None or gn == 0:
            i = int(np.argmax(y))
            return [self._start(xy[i, 0] + 1.0, xy[i, 1], max(y[i], 1e-6), n_mills)]
        r = min(2.0 * best_e / gn, self.max_range / 10)
        u = best_g / gn
        # Also next to each mill's strongest reading (a source is near where the field peaks).
        out = []
        peaks = [np.flatnonzero(mill == j) for j in range(n_mills)]
        peaks = sorted((m[np.argmax(y[m])] for m in peaks if len(m)), key=lambda i: -y[i])
        for i in peaks[:2]:  # the two mills that saw the strongest field
            s0 = y[i] if self.model == "image_charge" else max(y[i], 1e-6) * 4.0
            out.append(self._start(xy[i, 0] + 1.0, xy[i, 1] + 1.0, s0, n_mills))
        for sign in (1.0, -1.0):
            px, py = best_xy + sign * u * r
            s0 = best_e if self.model == "image_charge" else best_e * r * r
            out.append(self._start(px, py, s0, n_mills))
        return out
