"""K devils fitted jointly to several mills' readings: the source model and its least squares.

:func:`fit_sources` fits K sources jointly to every mill's readings with
``scipy.optimize.least_squares``: per source the position at a reference time, a constant
velocity (or none: static), log strength and, for the image-charge model, log charge height;
one offset per mill. Each reading is modelled at its own position and *time stamp*. The
parameter covariance is ``(J^T J)^-1`` of the weighted residuals' Jacobian at the solution,
scaled by the reduced chi-square when that exceeds 1; derived figures (speed, heading, charge,
position at any time) carry delta-method standard errors. :func:`fit_windowed` fits each
source's existence window (birth, death) too.

Field models (:data:`MODELS`): ``inverse_square`` E = S / max(r^2, r_min^2) (the paper's law,
S in V·m) and ``image_charge`` E = E0 H^3 / (r^2 + H^2)^{3/2} (E0 in V/m at the ground under the
devil, H the charge height). Body-agnostic and pure: arrays in, dataclasses out.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, field

import numpy as np
from scipy.optimize import least_squares

from marsbullet.brain.anomaly.pulses import Series, best_window, window_masks

MODELS = ("inverse_square", "image_charge")
#: Coulomb constant [N m^2 / C^2]: the image-charge devil's charge Q = -E0 H^2 / (2k).
COULOMB_K = 8.9875517923e9


@dataclass(frozen=True)
class Source:
    """One fitted devil: position (x, y) [m] at ``t_ref`` [s], velocity [m/s], strength
    (the model's units), charge height [m] (image charge; None otherwise), and standard errors.

    ``cov`` is the covariance of (x, y, vx, vy) (a static source: zeros for v)."""

    x: float
    y: float
    vx: float
    vy: float
    strength: float
    height: float | None
    t_ref: float
    cov: np.ndarray = field(repr=False, compare=False)
    sigma: dict = field(default_factory=dict, compare=False)
    #: The fitted existence window [s] (birth, death); unbounded unless fitted.
    t_on: float = -math.inf
    t_off: float = math.inf

    @property
    def speed(self) -> float:
        return math.hypot(self.vx, self.vy)

    @property
    def heading_deg(self) -> float:
        """Direction of travel, degrees counter-clockwise from +x."""
        return math.degrees(math.atan2(self.vy, self.vx))

    @property
    def charge(self) -> float | None:
        """The image-charge devil's charge Q [C] (negative aloft for E0 > 0)."""
        if self.height is None:
            return None
        return -self.strength * self.height**2 / (2.0 * COULOMB_K)

    def position(self, t: float) -> np.ndarray:
        dt = t - self.t_ref
        return np.array([self.x + self.vx * dt, self.y + self.vy * dt])

    def position_cov(self, t: float) -> np.ndarray:
        """2 x 2 covariance of :meth:`position` at ``t``."""
        dt = t - self.t_ref
        a = np.array([[1.0, 0.0, dt, 0.0], [0.0, 1.0, 0.0, dt]])
        return a @ self.cov @ a.T

    def closest_approach(self, point: Sequence[float]) -> float:
        """Time [s] the track passes closest to ``point`` (t_ref for a static source), within
        its existence window."""
        v2 = self.vx**2 + self.vy**2
        if v2 == 0:
            return self.t_ref
        t = self.t_ref + ((point[0] - self.x) * self.vx + (point[1] - self.y) * self.vy) / v2
        return min(max(t, self.t_on), self.t_off)

    def to_json(self) -> dict:
        window = {}
        if math.isfinite(self.t_on) or math.isfinite(self.t_off):
            window = {"t_on": self.t_on, "t_off": self.t_off}
        return {
            **window,
            "x": self.x,
            "y": self.y,
            "vx": self.vx,
            "vy": self.vy,
            "strength": self.strength,
            "height": self.height,
            "t_ref": self.t_ref,
            "speed": self.speed,
            "heading_deg": self.heading_deg,
            "charge": self.charge,
            "sigma": dict(self.sigma),
        }


@dataclass(frozen=True)
class SourceFit:
    """A K-source fit: sources, per-mill offsets (by mill index), chi-square, reading count,
    parameter count, BIC, and the raw parameter vector and covariance."""

    sources: tuple[Source, ...]
    offsets: dict[int, float]
    chi2: float
    n: int
    n_par: int
    success: bool
    p: np.ndarray = field(repr=False, compare=False)
    cov: np.ndarray = field(repr=False, compare=False)
    #: Each source's existence window [s] (None: every source always exists).
    windows: tuple[tuple[float, float], ...] | None = None

    @property
    def bic(self) -> float:
        return self.chi2 + self.n_par * math.log(max(self.n, 1))

    @property
    def reduced_chi2(self) -> float:
        return self.chi2 / max(self.n - self.n_par, 1)

    @property
    def k(self) -> int:
        return len(self.sources)


@dataclass(frozen=True)
class SourceModel:
    """The forward model of K sources plus mill offsets over one :class:`Series`.

    Parameter vector: per source ``x, y, log|strength|, [log H], [vx, vy]``, then one offset per
    mill (in the order of ``mills``). Strengths share one ``polarity`` (+1 or -1)."""

    model: str = "image_charge"
    motion: bool = True
    r_min: float = 0.5
    polarity: float = 1.0
    log_h_max: float = 7.0  # the highest charge height, log [m] (7: 1.1 km)
    #: The mills' first-order lag [s]: a reading follows the field of ``lag`` s before (a
    #: lagged pulse is the pulse delayed), and births and deaths as :func:`window_masks`.
    lag: float = 0.0

    def __post_init__(self) -> None:
        if self.model not in MODELS:
            raise ValueError(f"unknown model {self.model!r}; known: {', '.join(MODELS)}")

    @property
    def per_source(self) -> int:
        return 3 + (self.model == "image_charge") + 2 * self.motion

    def profile(self, r2: np.ndarray, s: np.ndarray | float, h: np.ndarray | float) -> np.ndarray:
        """One source's field at squared horizontal distances ``r2``."""
        if self.model == "inverse_square":
            return s / np.maximum(r2, self.r_min**2)
        d = r2 + h * h
        return s * h**3 / (d * np.sqrt(d))

    def source_field(self, q: np.ndarray, xy: np.ndarray, dt: np.ndarray) -> np.ndarray:
        """Field of one source with parameters ``q`` at readings (xy, dt = t - t_ref)."""
        k = 3
        h = 1.0
        if self.model == "image_charge":
            h = np.exp(min(max(q[k], 0.0), self.log_h_max))  # H in [1 m, 1.1 km]
            k += 1
        sx, sy = q[0], q[1]
        if self.motion:
            sx = sx + q[k] * (dt - self.lag)
            sy = sy + q[k + 1] * (dt - self.lag)
        r2 = (xy[:, 0] - sx) ** 2 + (xy[:, 1] - sy) ** 2
        return self.polarity * self.profile(r2, np.exp(min(max(q[2], -30.0), 40.0)), h)

    def source_jacobian(self, q: np.ndarray, xy: np.ndarray, dt: np.ndarray):
        """(field (N,), d field / d q (N, per_source)) of one source, in closed form."""
        k = 3
        h = 1.0
        if self.model == "image_charge":
            h = np.exp(min(max(q[k], 0.0), self.log_h_max))
            k += 1
        sx, sy = q[0], q[1]
        if self.motion:
            sx = sx + q[k] * (dt - self.lag)
            sy = sy + q[k + 1] * (dt - self.lag)
        ex, ey = xy[:, 0] - sx, xy[:, 1] - sy
        r2 = ex * ex + ey * ey
        f = self.polarity * self.profile(r2, np.exp(min(max(q[2], -30.0), 40.0)), h)
        jac = np.empty((len(dt), self.per_source))
        if self.model == "inverse_square":
            inside = r2 < self.r_min**2
            g = np.where(inside, 0.0, 2.0 * f / np.where(inside, 1.0, r2))
        else:
            d = r2 + h * h
            g = 3.0 * f / d
        jac[:, 0] = g * ex  # d f / d x (the source moving towards the reading)
        jac[:, 1] = g * ey
        jac[:, 2] = f  # d f / d log strength
        k = 3
        if self.model == "image_charge":
            jac[:, 3] = g * r2  # d f / d log H = 3 f r^2 / (r^2 + H^2)
            k = 4
        if self.motion:
            jac[:, k] = jac[:, 0] * (dt - self.lag)
            jac[:, k + 1] = jac[:, 1] * (dt - self.lag)
        return f, jac

    def predict(self, p: np.ndarray, k: int, xy, dt, mill_index, masks=None) -> np.ndarray:
        """Every source's field (each times its existence mask, if ``masks``) plus offsets."""
        n = self.per_source
        e = np.zeros(len(dt))
        for j in range(k):
            f = self.source_field(p[j * n : (j + 1) * n], xy, dt)
            e = e + (f if masks is None else f * masks[j])
        return e + p[k * n :][mill_index]


def motion_sigma(vx: float, vy: float, cov_v: np.ndarray) -> dict[str, float]:
    """1-sigma of a track's speed [m/s] and heading [deg] from the covariance of its velocity
    (vx, vy), to first order; empty for a standing source (no heading)."""
    v2 = vx * vx + vy * vy
    if v2 <= 0:
        return {}
    gs = np.array([vx, vy]) / math.sqrt(v2)
    gh = np.array([-vy, vx]) / v2
    return {
        "speed": float(np.sqrt(max(gs @ cov_v @ gs, 0))),
        "heading_deg": math.degrees(float(np.sqrt(max(gh @ cov_v @ gh, 0)))),
    }


def _sources_from(
    model: SourceModel, p: np.ndarray, cov: np.ndarray, k: int, t_ref: float, windows=None
) -> tuple[Source, ...]:
    n = model.per_source
    out = []
    for j in range(k):
        q = p[j * n : (j + 1) * n]
        c = cov[j * n : (j + 1) * n, j * n : (j + 1) * n]
        idx = 3
        h = None
        if model.model == "image_charge":
            h = float(np.exp(min(max(q[idx], 0.0), model.log_h_max)))
            idx += 1
        vx = vy = 0.0
        cxyv = np.zeros((4, 4))
        cxyv[:2, :2] = c[:2, :2]
        if model.motion:
            vx, vy = float(q[idx]), float(q[idx + 1])
            sel = [0, 1, idx, idx + 1]
            cxyv = c[np.ix_(sel, sel)]
        s = model.polarity * float(np.exp(min(max(q[2], -30.0), 40.0)))
        sig = {
            "x": float(np.sqrt(max(c[0, 0], 0))),
            "y": float(np.sqrt(max(c[1, 1], 0))),
            # log parameters: sigma of the log is the relative sigma
            "strength_rel": float(np.sqrt(max(c[2, 2], 0))),
        }
        if h is not None:
            sig["height_rel"] = float(np.sqrt(max(c[3, 3], 0)))
            # Q ~ E0 H^2: var(log Q) = var(log E0) + 4 cov + 4 var(log H)
            sig["charge_rel"] = float(np.sqrt(max(c[2, 2] + 4 * c[2, 3] + 4 * c[3, 3], 0)))
        if model.motion:
            sig.update(motion_sigma(vx, vy, cxyv[2:, 2:]))
        on, off = (-math.inf, math.inf) if windows is None else windows[j]
        out.append(Source(float(q[0]), float(q[1]), vx, vy, s, h, t_ref, cxyv, sig, on, off))
    return tuple(out)


def fit_sources(
    series: Series,
    starts: Sequence[np.ndarray],
    model: SourceModel,
    t_ref: float,
    sigma: float | np.ndarray,
    offsets0: np.ndarray | None = None,
    max_nfev: int = 400,
    windows: Sequence[tuple[float, float]] | None = None,
) -> SourceFit:
    """Least squares of ``len(starts)`` sources (each a start vector of ``model.per_source``)
    plus one offset per mill to ``series``; ``sigma`` the reading error [V/m] (scalar or per
    reading). Time enters through each reading's own stamp: dt = t - ``t_ref``. ``windows``:
    each source exists only within its (birth, death) interval [s], held fixed here
    (:func:`fit_windowed` fits them); each window counts as two parameters."""
    k = len(starts)
    mills, mill_index = np.unique(series.mill, return_inverse=True)
    dt = series.t - t_ref
    w = 1.0 / np.broadcast_to(np.asarray(sigma, float), dt.shape)
    y = series.value
    if offsets0 is None:
        offsets0 = np.array([np.median(y[mill_index == i]) for i in range(len(mills))])
    p0 = np.concatenate([*map(np.asarray, starts), offsets0]) if k else np.asarray(offsets0)

    masks = window_masks(series.t, windows, model.lag)

    def resid(p):
        return (model.predict(p, k, series.xy, dt, mill_index, masks) - y) * w

    n = model.per_source

    def jac(p):
        out = np.zeros((len(dt), len(p)))
        for j in range(k):
            jj = model.source_jacobian(p[j * n : (j + 1) * n], series.xy, dt)[1]
            out[:, j * n : (j + 1) * n] = jj if masks is None else jj * masks[j][:, None]
        out[np.arange(len(dt)), k * n + mill_index] = 1.0
        return out * w[:, None]

    # Levenberg-Marquardt (MINPACK's QR; trf's SVD of a 20,000-row Jacobian costs 10x more).
    # Log strength and log height keep those positive without bounds.
    sol = least_squares(
        resid, p0, jac=jac, method="lm", x_scale="jac", max_nfev=max_nfev, ftol=1e-6, xtol=1e-6
    )
    chi2 = float(2.0 * sol.cost)
    n_par = len(p0)
    jac = sol.jac
    try:
        cov = np.linalg.pinv(jac.T @ jac)
    except np.linalg.LinAlgError:
        cov = np.full((n_par, n_par), np.inf)
    red = chi2 / max(len(y) - n_par, 1)
    cov = cov * max(red, 1.0)
    wins = None if windows is None else tuple((float(a), float(b)) for a, b in windows)
    return SourceFit(
        _sources_from(model, sol.x, cov, k, t_ref, wins),
        {int(m): float(sol.x[k * n + i]) for i, m in enumerate(mills)},
        chi2,
        len(y),
        n_par + (0 if windows is None else 2 * k),
        bool(sol.success),
        sol.x,
        cov,
        wins,
    )


def fit_windowed(
    series: Series,
    starts: Sequence[np.ndarray],
    model: SourceModel,
    t_ref: float,
    sigma: float | np.ndarray,
    offsets0: np.ndarray | None,
    windows0: Sequence[tuple[float, float]],
    rounds: int = 4,
) -> SourceFit:
    """:func:`fit_sources` with every source's existence window fitted too: alternately the
    least squares with the windows held, and each window set to the interval where its
    source, against the others' residual, lowers the chi-square most (:func:`best_window`,
    exact for that source). A source no interval helps keeps a window of one reading (it is
    then pruned as a null source). Stops when no window moves."""
    windows = [tuple(w) for w in windows0]
    sig = np.broadcast_to(np.asarray(sigma, float), series.t.shape)
    _mills, mill_index = np.unique(series.mill, return_inverse=True)
    dt = series.t - t_ref
    n = model.per_source
    fit = fit_sources(series, starts, model, t_ref, sigma, offsets0, windows=windows)
    for _ in range(rounds):
        k = fit.k
        q = _split(fit.p, model, k)
        fields = [model.source_field(qj, series.xy, dt) for qj in q]
        masks = window_masks(series.t, windows, model.lag)
        total = sum(f * m for f, m in zip(fields, masks, strict=True)) + fit.p[k * n :][mill_index]
        new = []
        for j in range(k):
            r = series.value - (total - fields[j] * masks[j])  # what source j is left to explain
            gain = (fields[j] ** 2 - 2.0 * r * fields[j]) / sig**2
            w = best_window(series.t, gain)
            t_mid = float(series.t[int(np.argmax(np.abs(fields[j])))])
            new.append(w if w is not None else (t_mid, t_mid))
        if all(
            abs(a[0] - b[0]) + abs(a[1] - b[1]) < 1e-9 for a, b in zip(new, windows, strict=True)
        ):
            break
        windows = new
        fit = fit_sources(series, q, model, t_ref, sigma, fit.p[k * n :], windows=windows)
    return fit


def _split(p: np.ndarray, model: SourceModel, k: int) -> list[np.ndarray]:
    n = model.per_source
    return [p[j * n : (j + 1) * n] for j in range(k)]
