"""Passing dust devils seen by standing field mills: pulses in time, tracks by joint least squares.

A mill that stands still sees a devil pass as a pulse in time. This module turns the time series
of several standing (or moving) mills into devil tracks:

* :func:`noise_level` and :func:`detect_pulses` — per mill, the baseline (the mill's offset), the
  noise (from first differences, so a slow pulse does not inflate it) and the pulses above it,
  each fitted by the single-station Lorentzian in time ``b + A / (1 + ((t - t0) / w)^2)``
  (the fit used for pressure drops at a lander): peak time, amplitude and half-width;
* :func:`group_pulses` — pulses of several mills that overlap in time are one event;
* :func:`fit_sources` — K sources fitted jointly to every mill's readings with
  ``scipy.optimize.least_squares``: per source the position at a reference time, a constant
  velocity (or none: static), log strength and, for the image-charge model, log charge height;
  one offset per mill. Each reading is modelled at its own position and *time stamp*. The
  parameter covariance is ``(J^T J)^-1`` of the weighted residuals' Jacobian at the solution,
  scaled by the reduced chi-square when that exceeds 1; derived figures (speed, heading, charge,
  position at any time) carry delta-method standard errors;
* :func:`fit_passes` and :func:`select_sources` — K = 1..``k_max`` chosen by the Bayesian
  information criterion ``chi2 + p ln n``; each added source is started by a grid search over
  tracks (heading x cross-track offset x speed, passing the mill with the largest residual at
  its residual peak) or, for static sources, over candidate positions (e.g. DBSCAN cluster
  centres), in which strength and offsets are solved linearly (variable projection).

Field models (:data:`MODELS`): ``inverse_square`` E = S / max(r^2, r_min^2) (the paper's law,
S in V·m) and ``image_charge`` E = E0 H^3 / (r^2 + H^2)^{3/2} (E0 in V/m at the ground under the
devil, H the charge height). Readings at or beyond ``saturation`` are censored.
Body-agnostic and pure: arrays in, dataclasses out.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field

import numpy as np
from scipy.optimize import least_squares

MODELS = ("inverse_square", "image_charge")
#: Coulomb constant [N m^2 / C^2]: the image-charge devil's charge Q = -E0 H^2 / (2k).
COULOMB_K = 8.9875517923e9


@dataclass(frozen=True)
class Series:
    """Readings of several mills: position [m], time [s], value [V/m], mill index (N each)."""

    xy: np.ndarray
    t: np.ndarray
    value: np.ndarray
    mill: np.ndarray

    @staticmethod
    def of(xy, t, value, mill) -> Series:
        return Series(
            np.asarray(xy, float).reshape(-1, 2),
            np.asarray(t, float).ravel(),
            np.asarray(value, float).ravel(),
            np.asarray(mill, int).ravel(),
        )

    def __len__(self) -> int:
        return len(self.t)

    def take(self, index: np.ndarray) -> Series:
        return Series(self.xy[index], self.t[index], self.value[index], self.mill[index])

    def window(self, t0: float, t1: float) -> Series:
        return self.take(np.flatnonzero((self.t >= t0) & (self.t <= t1)))

    @property
    def mills(self) -> np.ndarray:
        return np.unique(self.mill)


# ---------------------------------------------------------------------------- pulses
@dataclass(frozen=True)
class Pulse:
    """One mill's pulse: peak time t0 [s], signed amplitude above the baseline [V/m],
    half-width at half maximum w [s] (Lorentzian), the detection window, and the mill."""

    mill: int
    t0: float
    amplitude: float
    width: float
    t_start: float
    t_end: float
    x: float
    y: float


def noise_level(values: np.ndarray) -> float:
    """Robust white-noise sigma of a time series from its first differences (MAD / sqrt 2)."""
    if len(values) < 3:
        return 0.0
    d = np.diff(values)
    return float(1.4826 * np.median(np.abs(d - np.median(d))) / math.sqrt(2.0))


def _smooth(v: np.ndarray, n: int) -> np.ndarray:
    if n <= 1 or len(v) < n:
        return v
    c = np.cumsum(np.concatenate([[0.0], v]))
    out = (c[n:] - c[:-n]) / n
    pad = n // 2
    return np.concatenate([np.full(pad, out[0]), out, np.full(len(v) - len(out) - pad, out[-1])])


def lorentzian_fit(t: np.ndarray, v: np.ndarray, baseline: float) -> tuple[float, float, float]:
    """(t0, A, w) of ``baseline + A / (1 + ((t - t0)/w)^2)`` fitted to one mill's pulse."""
    i = int(np.argmax(np.abs(v - baseline)))
    a0 = float(v[i] - baseline)
    half = np.abs(v - baseline) >= 0.5 * abs(a0)
    w0 = max(0.5 * float(np.ptp(t[half])) if half.sum() > 1 else 1.0, 1e-3)

    def resid(p):
        return baseline + p[1] / (1.0 + ((t - p[0]) / p[2]) ** 2) - v

    sol = least_squares(resid, [float(t[i]), a0, w0], method="lm", max_nfev=200)
    t0, a, w = sol.x
    return float(t0), float(a), float(abs(w))


def detect_pulses(
    series: Series,
    threshold: float = 8.0,
    smooth_s: float = 1.0,
    min_amplitude: float = 0.0,
    merge_s: float = 5.0,
) -> list[Pulse]:
    """Pulses in every mill's time series: where the ``smooth_s`` running mean departs from the
    mill's baseline (its median) by more than ``threshold`` standard errors of that mean (and by
    ``min_amplitude`` V/m), windows closer than ``merge_s`` merged; each fitted by
    :func:`lorentzian_fit`. Sorted by peak time."""
    out = []
    for m in series.mills:
        s = series.take(np.flatnonzero(series.mill == m))
        order = np.argsort(s.t, kind="stable")
        t, v = s.t[order], s.value[order]
        if len(t) < 5:
            continue
        dt = float(np.median(np.diff(t))) if len(t) > 1 else 1.0
        n = max(1, round(smooth_s / max(dt, 1e-9)))
        sigma = noise_level(v)
        base = float(np.median(v))
        sm = _smooth(v, n)
        floor = max(threshold * sigma / math.sqrt(n), min_amplitude, 1e-9 * (abs(base) + 1))
        hot = np.abs(sm - base) > floor
        if not hot.any():
            continue
        edges = np.flatnonzero(np.diff(np.concatenate([[0], hot.astype(int), [0]])))
        spans = [[t[a], t[b - 1]] for a, b in zip(edges[::2], edges[1::2], strict=True)]
        merged = [spans[0]]
        for a, b in spans[1:]:
            if a - merged[-1][1] <= merge_s:
                merged[-1][1] = b
            else:
                merged.append([a, b])
        for a, b in merged:
            pad = max(b - a, 2 * smooth_s)
            sel = (t >= a - pad) & (t <= b + pad)
            t0, amp, w = lorentzian_fit(t[sel], v[sel], base)
            if not a - pad <= t0 <= b + pad:
                t0 = float(t[sel][np.argmax(np.abs(v[sel] - base))])
            i = int(np.argmin(np.abs(t - t0)))
            out.append(Pulse(int(m), t0, amp, w, float(a), float(b), *map(float, s.xy[order][i])))
    return sorted(out, key=lambda p: (p.t0, p.mill))


def group_pulses(pulses: Sequence[Pulse], gap: float = 0.0) -> list[list[Pulse]]:
    """Pulses whose windows (widened by ``gap`` s) overlap, across mills, as one event each."""
    groups: list[list[Pulse]] = []
    end = -math.inf
    for p in sorted(pulses, key=lambda p: p.t_start):
        if groups and p.t_start - gap <= end:
            groups[-1].append(p)
            end = max(end, p.t_end + gap)
        else:
            groups.append([p])
            end = p.t_end + gap
    return groups


# ---------------------------------------------------------------------------- sources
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


def window_masks(t: np.ndarray, windows, lag: float = 0.0) -> list[np.ndarray] | None:
    """(N,) masks of readings at times ``t``: 1 inside each window, 0 outside (None: no
    windows). With a mill ``lag`` [s] (first order) a birth is a step the mill follows as
    1 - exp(-(t - t_on) / lag), and a death one it forgets as exp(-(t - t_off) / lag)."""
    if windows is None:
        return None
    if lag <= 0:
        return [((t >= a) & (t <= b)).astype(float) for a, b in windows]
    out = []
    for a, b in windows:
        rise = np.where(t >= a, -np.expm1(-np.maximum(t - a, 0.0) / lag), 0.0)
        top = -math.expm1(-max(b - a, 0.0) / lag)
        out.append(np.where(t <= b, rise, top * np.exp(-np.maximum(t - b, 0.0) / lag)))
    return out


def best_window(t: np.ndarray, gain: np.ndarray) -> tuple[float, float] | None:
    """The time interval whose readings' summed ``gain`` is lowest (the readings taken in time
    order; an exact minimum-sum run), or None when no interval lowers it."""
    order = np.argsort(t, kind="stable")
    c = np.concatenate([[0.0], np.cumsum(gain[order])])
    run_max = np.maximum.accumulate(c)
    j = int(np.argmin(c - run_max))
    if c[j] - run_max[j] >= 0.0:
        return None
    i = int(np.argmax(c[: j + 1]))
    return float(t[order[i]]), float(t[order[j - 1]])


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
            v2 = vx * vx + vy * vy
            if v2 > 0:
                gs = np.array([vx, vy]) / math.sqrt(v2)
                gh = np.array([-vy, vx]) / v2
                cv = cxyv[2:, 2:]
                sig["speed"] = float(np.sqrt(max(gs @ cv @ gs, 0)))
                sig["heading_deg"] = math.degrees(float(np.sqrt(max(gh @ cv @ gh, 0))))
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


# ---------------------------------------------------------------------------- starts
def _linear_solve(columns: np.ndarray, mill_index: np.ndarray, n_mills: int, y, w):
    """Batched weighted least squares of y ~ a * columns[c] + offsets[mill] for every candidate
    c; returns (chi2 (C,), a (C,))."""
    _c, n = columns.shape
    # Design per candidate: [col, onehot(mill)]; normal equations in closed form by blocks.
    onehot = np.zeros((n, n_mills))
    onehot[np.arange(n), mill_index] = 1.0
    ww = w * w
    b_oo = (onehot * ww[:, None]).T @ onehot  # (M, M) diagonal
    d = np.diag(b_oo)
    b_co = (columns * ww) @ onehot  # (C, M)
    b_cc = (columns * columns * ww).sum(axis=1)  # (C,)
    r_c = (columns * ww) @ y  # (C,)
    r_o = (onehot * ww[:, None]).T @ y  # (M,)
    # Eliminate the offsets: a = (r_c - b_co d^-1 r_o) / (b_cc - b_co d^-1 b_co^T)
    dinv = np.where(d > 0, 1.0 / np.maximum(d, 1e-300), 0.0)
    num = r_c - b_co @ (dinv * r_o)
    den = b_cc - (b_co * b_co) @ dinv
    a = np.where(den > 0, num / np.where(den > 0, den, 1.0), 0.0)
    off = dinv[None, :] * (r_o[None, :] - a[:, None] * b_co)  # (C, M)
    fitted = a[:, None] * columns + off[:, mill_index]
    chi2 = (((fitted - y[None, :]) * w[None, :]) ** 2).sum(axis=1)
    return chi2, a


def track_candidates(
    centre: np.ndarray,
    speed_hint: float | None,
    headings: int = 24,
    offsets: Sequence[float] = tuple(range(-80, 81, 10)),
    speeds: Sequence[float] = (1.5, 3.0, 5.0, 8.0, 12.0, 20.0, 30.0),
    wind_deg: float | None = None,
) -> np.ndarray:
    """(C, 4) candidate tracks x, y (at the reference time), vx, vy: every heading, passing
    ``centre`` at each cross-track offset, at each speed (and the hint's 0.7x, 1x, 1.4x).
    With ``wind_deg`` only headings within 90 degrees of the wind (devils move with it)."""
    sp = list(speeds)
    if speed_hint is not None and np.isfinite(speed_hint) and speed_hint > 0:
        sp += [0.7 * speed_hint, speed_hint, 1.4 * speed_hint]
    out = []
    for i in range(headings):
        a = 2 * math.pi * i / headings
        if wind_deg is not None:
            gap = (math.degrees(a) - wind_deg + 180.0) % 360.0 - 180.0
            if abs(gap) >= 90.0:
                continue
        u = np.array([math.cos(a), math.sin(a)])
        nrm = np.array([-u[1], u[0]])
        for c in offsets:
            p = centre + c * nrm
            for s in sp:
                out.append([p[0], p[1], s * u[0], s * u[1]])
    return np.array(out)


def _decimate(series: Series, per_mill: int) -> Series:
    keep = []
    for m in series.mills:
        idx = np.flatnonzero(series.mill == m)
        step = max(1, len(idx) // per_mill)
        keep.append(idx[::step])
    return series.take(np.sort(np.concatenate(keep)))


def grid_start(
    series: Series,
    residual: np.ndarray,
    model: SourceModel,
    t_ref: float,
    candidates: np.ndarray,
    sigma: np.ndarray,
    h_guess: float,
    top: int = 3,
    window: tuple[float, float] | None = None,
) -> list[np.ndarray]:
    """The ``top`` best start vectors for one more source among ``candidates`` ((C, 4) tracks
    x, y, vx, vy at ``t_ref``, or (C, 2) static positions): strength and offsets solved
    linearly against ``residual`` for each; distinct starts (> 5 m apart at t_ref).
    ``window``: every candidate exists only within it (birth, death) [s]."""
    mills, mill_index = np.unique(series.mill, return_inverse=True)
    dt = series.t - t_ref
    cand = np.asarray(candidates, float)
    if cand.shape[1] == 2:
        cand = np.column_stack([cand, np.zeros((len(cand), 2))])
    best: list[tuple[float, np.ndarray]] = []
    h = h_guess if model.model == "image_charge" else 1.0
    for chunk in np.array_split(np.arange(len(cand)), max(1, len(cand) // 256)):
        c = cand[chunk]
        sx = c[:, 0:1] + c[:, 2:3] * dt[None, :]
        sy = c[:, 1:2] + c[:, 3:4] * dt[None, :]
        r2 = (series.xy[None, :, 0] - sx) ** 2 + (series.xy[None, :, 1] - sy) ** 2
        cols = model.polarity * model.profile(r2, 1.0, h)
        if window is not None:
            cols = cols * ((series.t >= window[0]) & (series.t <= window[1]))[None, :]
        chi2, a = _linear_solve(cols, mill_index, len(mills), residual, 1.0 / sigma)
        chi2 = np.where(a > 0, chi2, np.inf)  # a source of the devils' own polarity only
        for i in np.argsort(chi2)[: 4 * top]:
            if np.isfinite(chi2[i]):
                best.append((float(chi2[i]), np.concatenate([c[i], [a[i]]])))
    best.sort(key=lambda b: b[0])
    out: list[np.ndarray] = []
    for _, b in best:
        if any(math.hypot(b[0] - o[0], b[1] - o[1]) < 5.0 for o in out):
            continue
        out.append(b)
        if len(out) == top:
            break
    starts = []
    for b in out:
        q = [b[0], b[1], math.log(max(b[4], 1e-12))]
        if model.model == "image_charge":
            q.append(math.log(h_guess))
        if model.motion:
            q += [b[2], b[3]]
        starts.append(np.array(q))
    return starts


# ---------------------------------------------------------------------------- selection
@dataclass(frozen=True)
class Selection:
    """The fits for K = 1..k_max and the one BIC chose."""

    fits: tuple[SourceFit, ...]
    best: SourceFit | None

    @property
    def bics(self) -> list[float]:
        return [f.bic for f in self.fits]


def _split(p: np.ndarray, model: SourceModel, k: int) -> list[np.ndarray]:
    n = model.per_source
    return [p[j * n : (j + 1) * n] for j in range(k)]


def select_sources(
    series: Series,
    model: SourceModel,
    t_ref: float,
    sigma: np.ndarray,
    new_source: Callable[[np.ndarray, SourceFit | None], list],
    k_max: int = 4,
    small: Series | None = None,
    small_sigma: np.ndarray | None = None,
    bounds: Sequence[float] | None = None,
    windows: bool = False,
    max_height: float | None = None,
) -> Selection:
    """Fit K = 1..``k_max`` sources, each K started from the K-1 solution plus the starts
    ``new_source(residual, previous_fit)`` proposes for one more source (the best of them kept),
    and choose K by BIC. Stops adding once BIC has risen twice in a row. With ``small`` (a
    decimated copy of ``series``, errors ``small_sigma``) the K are fitted and chosen on it and
    only the chosen K is refitted on every reading. ``bounds`` (x0, y0, x1, y1) [m]: a source
    whose position at ``t_ref`` falls outside is pruned like a null source (a far-off source
    fitted to a smooth residual is a background, not a devil); so is one whose charge height
    exceeds ``max_height`` [m] (a bowl of field so broad that the mills' offsets absorb its
    level and only its curvature is fitted). ``windows``: every source has
    an existence window, fitted with it (:func:`fit_windowed`); ``new_source`` then proposes
    (start, window) pairs."""
    if small is None:
        small, small_sigma = series, sigma
    fits: list[SourceFit] = []
    prev: SourceFit | None = None
    n = model.per_source
    rises = 0
    n_mills = len(np.unique(series.mill))
    for k in range(1, k_max + 1):
        if k * n + n_mills >= len(small):  # more parameters than readings: no fit
            break
        if prev is None:
            residual = series.value - np.median(series.value)
            base = []
            offsets0 = None
        else:
            mills, mill_index = np.unique(series.mill, return_inverse=True)
            off = np.array([prev.offsets[int(m)] for m in mills])
            residual = series.value - model.predict(
                prev.p,
                prev.k,
                series.xy,
                series.t - t_ref,
                mill_index,
                window_masks(series.t, prev.windows, model.lag),
            )
            residual = residual + off[mill_index]  # the new source's grid re-fits the offsets
            base = [prev.p[j * n : (j + 1) * n] for j in range(prev.k)]
            offsets0 = off
        best = None
        for start in new_source(residual, prev):
            if windows:
                q, w = start
                wins = [*(prev.windows if prev is not None else ()), w]
                fit = fit_windowed(small, [*base, q], model, t_ref, small_sigma, offsets0, wins)
            else:
                fit = fit_sources(small, [*base, start], model, t_ref, small_sigma, offsets0)
            if not all(admissible(q, bounds, max_height) for q in fit.sources):
                # a source that ran off the site: this start's fit without it, if any is left
                fit = _prune(fit, small, model, t_ref, small_sigma, bounds, max_height)
                if fit is None:
                    continue
            if best is None or fit.chi2 < best.chi2:
                best = fit
        if best is None:
            break
        fits.append(best)
        pruned = _prune(best, small, model, t_ref, small_sigma, bounds, max_height)
        if pruned is not None:  # a source that explains nothing detectable: fit without it
            fits.append(pruned)
            if pruned.bic < best.bic:
                best = pruned
        if prev is not None and best.bic >= prev.bic:
            rises += 1
            if rises >= 2:
                break
        else:
            rises = 0
        prev = best
    chosen = min(fits, key=lambda f: f.bic) if fits else None
    if chosen is not None and small is not series:  # the chosen K, on every reading
        starts, off0 = _split(chosen.p, model, chosen.k), chosen.p[chosen.k * n :]
        if chosen.windows is not None:
            chosen = fit_windowed(series, starts, model, t_ref, sigma, off0, chosen.windows, 2)
        else:
            chosen = fit_sources(series, starts, model, t_ref, sigma, off0)
    return Selection(tuple(fits), chosen)


def inside(x: float, y: float, bounds: Sequence[float] | None) -> bool:
    """Is (x, y) within ``bounds`` (x0, y0, x1, y1)? Always, without bounds."""
    return bounds is None or (bounds[0] <= x <= bounds[2] and bounds[1] <= y <= bounds[3])


def admissible(
    src: Source, bounds: Sequence[float] | None, max_height: float | None = None
) -> bool:
    """A source on the site (:func:`inside` ``bounds``) no higher than ``max_height``."""
    high = max_height is not None and src.height is not None and src.height > max_height
    return inside(src.x, src.y, bounds) and not high


def _prune(
    fit: SourceFit,
    series: Series,
    model: SourceModel,
    t_ref: float,
    sigma: np.ndarray,
    bounds: Sequence[float] | None = None,
    max_height: float | None = None,
) -> SourceFit | None:
    """The fit refitted without its null sources (whose field nowhere reaches 3 reading errors)
    and those outside ``bounds``, or None when every source is seen and inside."""
    n = model.per_source
    dt = series.t - t_ref
    masks = window_masks(series.t, fit.windows, model.lag) or [1.0] * fit.k
    keep = [
        j
        for j, q in enumerate(_split(fit.p, model, fit.k))
        if np.max(np.abs(model.source_field(q, series.xy, dt) * masks[j]) / sigma) >= 3.0
        and admissible(fit.sources[j], bounds, max_height)
    ]
    if len(keep) == fit.k or not keep:
        return None
    q = _split(fit.p, model, fit.k)
    starts, off0 = [q[j] for j in keep], fit.p[fit.k * n :]
    if fit.windows is not None:
        wins = [fit.windows[j] for j in keep]
        return fit_windowed(series, starts, model, t_ref, sigma, off0, wins)
    return fit_sources(series, starts, model, t_ref, sigma, off0)


def _sigma_per_reading(series: Series, sigma: float | None, floor: float) -> np.ndarray:
    """Reading errors: ``sigma`` if given, else each mill's :func:`noise_level`, at least
    ``floor`` (a noise-free mill still gets a finite weight)."""
    out = np.empty(len(series))
    for m in series.mills:
        sel = series.mill == m
        if sigma is None:
            order = np.argsort(series.t[sel], kind="stable")
            s = noise_level(series.value[sel][order])
        else:
            s = sigma
        out[sel] = max(s, floor)
    return out


def _polarity(series: Series, standing: bool) -> float:
    """The devils' sign: of the largest departure from a mill's median for standing mills
    (their median is the offset), of the largest reading for roving ones (their median is
    the field where they went)."""
    dev = series.value - _baselines(series) if standing else series.value
    return 1.0 if dev[np.argmax(np.abs(dev))] >= 0 else -1.0


@dataclass(frozen=True)
class PassFitter:
    """Tracks of devils passing mills: K chosen by BIC, starts from the residuals' grid search.

    Attributes:
        model: field model (:data:`MODELS`) of the run.
        sigma: reading error [V/m]; None: estimated per mill from the data.
        saturation: readings with |value| >= this are censored [V/m]; None: none.
        k_max: most devils in one event.
        h_guess: charge height start [m] (image charge).
        motion: fit velocities (False: static sources, e.g. for a roving team's readings).
        max_per_mill: readings per mill used by the start grid search (decimated).
        select_per_mill: readings per mill the K = 1..k_max fits are chosen on (decimated);
            the chosen K is then refitted on every reading.
        wind_deg: the expected direction of travel [deg from +x]; None: any. Mills on one
            line cannot tell a track from its mirror image in that line (every distance to
            the line is the same): the wind decides, and a line array needs it.
        rel_error: added to the reading error, times |reading| (model error near a devil).
        bounds: (x0, y0, x1, y1) [m] where a source may be at the reference time (the site);
            None: anywhere. See :func:`select_sources`.
        max_height: the highest charge height [m] a source may have (None: 1.1 km): the fit
            holds H at or below it.
        lag: the mills' first-order lag [s]: each reading is the field of ``lag`` s before,
            and (with ``windows``) a devil's birth and death are steps the mills follow.
        windows: fit each devil's existence window (birth, death) too: devils born or dying
            within the mills' reach make steps a track alone cannot explain.
    """

    model: str = "image_charge"
    sigma: float | None = None
    saturation: float | None = 20_000.0
    k_max: int = 4
    h_guess: float = 75.0
    motion: bool = True
    max_per_mill: int = 150
    select_per_mill: int = 600
    sigma_floor: float = 1e-3
    wind_deg: float | None = None
    rel_error: float = 0.0
    bounds: tuple[float, float, float, float] | None = None
    windows: bool = False
    max_height: float | None = None
    lag: float = 0.0

    def prepare(self, series: Series) -> tuple[Series, np.ndarray, SourceModel]:
        keep = np.ones(len(series), bool)
        if self.saturation is not None:
            keep = np.abs(series.value) < self.saturation
        s = series.take(np.flatnonzero(keep))
        sigma = _sigma_per_reading(s, self.sigma, self.sigma_floor) + self.rel_error * np.abs(
            s.value
        )
        pol = _polarity(s, self.motion) if len(s) else 1.0
        log_h_max = 7.0 if self.max_height is None else math.log(self.max_height)
        model = SourceModel(
            self.model, self.motion, polarity=pol, log_h_max=log_h_max, lag=self.lag
        )
        return s, sigma, model

    def fit(
        self,
        series: Series,
        t_ref: float | None = None,
        candidates: np.ndarray | None = None,
        speed_hint: float | None = None,
    ) -> Selection:
        """Sources in ``series``; ``t_ref`` defaults to the strongest residual's time.
        ``candidates``: static start positions (C, 2) or tracks (C, 4), offered for every
        source besides the grid about the strongest residual."""
        s, sigma, model = self.prepare(series)
        if len(s) < 4:
            return Selection((), None)
        if t_ref is None:
            dev = np.abs(s.value - _baselines(s))
            t_ref = float(s.t[int(np.argmax(dev))])
        grid = _decimate(s, self.max_per_mill)
        small = _decimate(s, self.select_per_mill)
        # the full series' per-mill errors (decimation would inflate the first differences)
        per = {int(m): float(np.min(sigma[s.mill == m])) for m in s.mills}

        def errors(sub: Series) -> np.ndarray:
            return np.array([per[int(m)] for m in sub.mill]) + self.rel_error * np.abs(sub.value)

        small_sigma, grid_sigma = errors(small), errors(grid)

        def new_source(residual: np.ndarray, prev: SourceFit | None) -> list[np.ndarray]:
            res_grid = _residual_on(grid, s, residual)
            # the strongest residual of the devils' polarity: where one more source is wanted
            dev = model.polarity * (res_grid - _baselines(grid, res_grid))
            i = int(np.argmax(dev))
            centre = grid.xy[i]
            if self.motion:
                t_peak = float(grid.t[i])
                cand = track_candidates(centre, speed_hint, wind_deg=self.wind_deg)
                # candidates pass the peak mill at its residual peak: move them to t_ref
                cand[:, 0] -= cand[:, 2] * (t_peak - t_ref)
                cand[:, 1] -= cand[:, 3] * (t_peak - t_ref)
            else:  # static: a grid about the strongest residual, and the given candidates
                g = np.arange(-60.0, 60.1, 6.0)
                gx, gy = np.meshgrid(g, g)
                cand = np.column_stack([gx.ravel(), gy.ravel()]) + centre
            if candidates is not None and len(candidates):
                cand = np.concatenate([np.asarray(candidates, float), cand[:, : cand.shape[1]]])
            if not self.windows:
                return grid_start(grid, res_grid, model, t_ref, cand, grid_sigma, self.h_guess)
            # the new source's window: where the peak mill's residual stands above its noise
            own = grid.mill == grid.mill[i]
            z = dev[own] / grid_sigma[own]
            w = best_window(grid.t[own], 1.0 - z) or (float(grid.t[i]), float(grid.t[i]))
            starts = grid_start(
                grid, res_grid, model, t_ref, cand, grid_sigma, self.h_guess, window=w
            )
            return [(q, w) for q in starts]

        return select_sources(
            s,
            model,
            t_ref,
            sigma,
            new_source,
            self.k_max,
            small,
            small_sigma,
            self.bounds,
            self.windows,
            self.max_height,
        )


def _baselines(s: Series, values: np.ndarray | None = None) -> np.ndarray:
    v = s.value if values is None else values
    out = np.empty(len(s))
    for m in s.mills:
        sel = s.mill == m
        out[sel] = np.median(v[sel])
    return out


def _residual_on(small: Series, full: Series, residual: np.ndarray) -> np.ndarray:
    """The full series' residual at the decimated series' readings (matched by mill and time)."""
    out = np.empty(len(small))
    for m in small.mills:
        fs = np.flatnonzero(full.mill == m)
        ss = np.flatnonzero(small.mill == m)
        order = np.argsort(full.t[fs], kind="stable")
        pos = np.searchsorted(full.t[fs][order], small.t[ss])
        pos = np.clip(pos, 0, len(fs) - 1)
        out[ss] = residual[fs[order][pos]]
    return out
