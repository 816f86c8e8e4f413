"""Pulses in mills' time series: the baseline, the noise, the pulses above it, time windows.

* :func:`noise_level` and :func:`detect_pulses` — per mill, the baseline (the mill's offset), the
  noise (from first differences, so a slow pulse does not inflate it) and the pulses above it,
  each fitted by the single-station Lorentzian in time ``b + A / (1 + ((t - t0) / w)^2)``
  (the fit used for pressure drops at a lander): peak time, amplitude and half-width;
* :func:`group_pulses` — pulses of several mills that overlap in time are one event;
* :func:`window_masks` and :func:`best_window` — a devil's existence window (birth, death) as
  a mask over reading times, and the interval where a source helps a fit most.

:class:`Series` holds the readings of several mills that every fit in
:mod:`marsbullet.brain.anomaly.passes` takes. Body-agnostic and pure: arrays in, dataclasses out.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
from scipy.optimize import least_squares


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


# ---------------------------------------------------------------------------- windows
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
