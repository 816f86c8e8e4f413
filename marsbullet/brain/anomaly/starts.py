"""Starts for one more source: a grid search over tracks or positions, solved linearly.

Each added source is started by a grid search over tracks (heading x cross-track offset x
speed, passing the mill with the largest residual at its residual peak) or, for static sources,
over candidate positions (e.g. DBSCAN cluster centres), in which strength and offsets are solved
linearly (variable projection).
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np

from marsbullet.brain.anomaly.pulses import Series
from marsbullet.brain.anomaly.sources import SourceModel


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
