"""Passing dust devils seen by standing field mills: pulses in time, tracks by joint least squares.

A mill that stands still sees a devil pass as a pulse in time. This module turns the time series
of several standing (or moving) mills into devil tracks:

* :mod:`~marsbullet.brain.anomaly.pulses` — per mill, the baseline, the noise and the pulses
  above it (:func:`noise_level`, :func:`detect_pulses`, :func:`group_pulses`);
* :mod:`~marsbullet.brain.anomaly.sources` — K sources fitted jointly to every mill's readings
  (:func:`fit_sources`, :func:`fit_windowed`) under a field model (:data:`MODELS`);
* :mod:`~marsbullet.brain.anomaly.starts` — each added source started by a grid search over
  tracks or static positions (:func:`grid_start`, :func:`track_candidates`);
* here, :class:`PassFitter` and :func:`select_sources` — K = 1..``k_max`` chosen by the Bayesian
  information criterion ``chi2 + p ln n``, each K started from the K-1 solution plus one more
  source. Readings at or beyond ``saturation`` are censored.

Every public name of those modules is importable from here too.
Body-agnostic and pure: arrays in, dataclasses out.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass

import numpy as np

from marsbullet.brain.anomaly.pulses import (
    Pulse,
    Series,
    best_window,
    detect_pulses,
    group_pulses,
    lorentzian_fit,
    noise_level,
    window_masks,
)
from marsbullet.brain.anomaly.sources import (
    COULOMB_K,
    MODELS,
    Source,
    SourceFit,
    SourceModel,
    _split,
    fit_sources,
    fit_windowed,
)
from marsbullet.brain.anomaly.starts import _decimate, grid_start, track_candidates

__all__ = [
    "COULOMB_K",
    "MODELS",
    "PassFitter",
    "Pulse",
    "Selection",
    "Series",
    "Source",
    "SourceFit",
    "SourceModel",
    "admissible",
    "best_window",
    "detect_pulses",
    "fit_sources",
    "fit_windowed",
    "grid_start",
    "group_pulses",
    "inside",
    "lorentzian_fit",
    "noise_level",
    "select_sources",
    "track_candidates",
    "window_masks",
]


@dataclass(frozen=True)
class Selection:
    """The fits for K = 1..k_max and the one BIC chose."""

    fits: tuple[SourceFit, ...]
    best: SourceFit | None

    @property
    def bics(self) -> list[float]:
        return [f.bic for f in self.fits]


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
