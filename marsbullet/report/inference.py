"""Small-sample inference of the validation study (docs/validation.md, "Analysis plan").

Plain functions on arrays: the paired Student t (intervals, two- and one-sided p, TOST), the
Wilcoxon signed-rank test beside it (two- and one-sided p), Holm's
step-down adjustment, the exact Clopper-Pearson interval of a proportion, and the Kaplan-Meier
estimate of time to finish with its median and restricted mean. No random state: a coverage
check draws its data from a generator it is given (tests/report/test_inference.py).
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np
from scipy import stats


def _clean(x: Sequence[float] | np.ndarray) -> np.ndarray:
    a = np.asarray(x, dtype=float).ravel()
    return a[~np.isnan(a)]


def _mean_se(x: np.ndarray) -> tuple[float, float]:
    return float(x.mean()), float(x.std(ddof=1) / math.sqrt(x.size))


def t_interval(x: Sequence[float] | np.ndarray, level: float) -> tuple[float, float, float]:
    """(mean, low, high): the Student t interval of the mean of ``x`` (NaN left out); NaN
    bounds below 2 values. A constant sample has a zero-width interval."""
    a = _clean(x)
    if a.size == 0:
        return math.nan, math.nan, math.nan
    if a.size < 2:
        return float(a[0]), math.nan, math.nan
    m, se = _mean_se(a)
    h = float(stats.t.ppf(0.5 + level / 2, a.size - 1)) * se
    return m, m - h, m + h


def _t_cdf(m: float, se: float, df: int, bound: float) -> float:
    """P(T <= (m - bound) / se), a zero standard error handled as the limit (a point mass)."""
    if se == 0.0:
        return 1.0 if m > bound else 0.0 if m < bound else 0.5
    return float(stats.t.cdf((m - bound) / se, df))


def p_two_sided(x: Sequence[float] | np.ndarray, mu0: float = 0.0) -> float:
    """Two-sided t-test p of H0 mean = ``mu0``; 1 below 2 values (no test)."""
    a = _clean(x)
    if a.size < 2:
        return 1.0
    m, se = _mean_se(a)
    if se == 0.0:
        return 1.0 if m == mu0 else 0.0
    return float(2 * stats.t.sf(abs(m - mu0) / se, a.size - 1))


def p_below(x: Sequence[float] | np.ndarray, bound: float) -> float:
    """One-sided p of H0 mean >= ``bound`` (against mean < bound); 1 below 2 values."""
    a = _clean(x)
    if a.size < 2:
        return 1.0
    m, se = _mean_se(a)
    return _t_cdf(m, se, a.size - 1, bound)


def p_above(x: Sequence[float] | np.ndarray, bound: float) -> float:
    """One-sided p of H0 mean <= ``bound`` (against mean > bound); 1 below 2 values."""
    a = _clean(x)
    if a.size < 2:
        return 1.0
    m, se = _mean_se(a)
    return 1.0 - _t_cdf(m, se, a.size - 1, bound)


def p_equivalent(x: Sequence[float] | np.ndarray, margin: float) -> float:
    """TOST p: the mean lies within (-margin, +margin) when both one-sided tests reject."""
    return max(p_above(x, -margin), p_below(x, margin))


def _signed_rank(a: np.ndarray, alternative: str) -> float:
    """Wilcoxon signed-rank p of ``a`` about 0 (zeros dropped, exact without ties at small n);
    1 with fewer than 2 non-zero differences (no test)."""
    a = a[a != 0.0]
    if a.size < 2:
        return 1.0
    return float(stats.wilcoxon(a, alternative=alternative).pvalue)


def w_two_sided(x: Sequence[float] | np.ndarray, mu0: float = 0.0) -> float:
    """Two-sided Wilcoxon signed-rank p of H0 the differences are symmetric about ``mu0``."""
    return _signed_rank(_clean(x) - mu0, "two-sided")


def w_above(x: Sequence[float] | np.ndarray, bound: float) -> float:
    """One-sided Wilcoxon signed-rank p of H0 centre <= ``bound`` (against > bound)."""
    return _signed_rank(_clean(x) - bound, "greater")


def holm(pvalues: Sequence[float]) -> list[float]:
    """Holm's step-down adjusted p-values (reject where adjusted p < alpha), in input order."""
    p = np.asarray(pvalues, dtype=float)
    m = p.size
    order = np.argsort(p, kind="stable")
    adjusted = np.empty(m)
    running = 0.0
    for rank, i in enumerate(order):
        running = max(running, min(1.0, (m - rank) * p[i]))  # monotone step-down
        adjusted[i] = running
    return adjusted.tolist()


def clopper_pearson(k: int, n: int, level: float) -> tuple[float, float]:
    """Exact (Clopper-Pearson) interval of a proportion k / n; (nan, nan) when n == 0."""
    if n == 0:
        return math.nan, math.nan
    a = 1 - level
    lo = 0.0 if k == 0 else float(stats.beta.ppf(a / 2, k, n - k + 1))
    hi = 1.0 if k == n else float(stats.beta.ppf(1 - a / 2, k + 1, n - k))
    return lo, hi


def kaplan_meier(times: Sequence[float], finished: Sequence[bool]) -> tuple[np.ndarray, np.ndarray]:
    """(t, S): the step function of the probability of *not yet finished* after t, with runs
    that did not finish censored at their time (ties: finishes before censorings)."""
    t = np.asarray(times, dtype=float)
    e = np.asarray(finished, dtype=bool)
    at, surv = [0.0], [1.0]
    s = 1.0
    for u in np.unique(t[e]):
        at_risk = int(np.sum(t >= u))
        d = int(np.sum((t == u) & e))
        s *= 1.0 - d / at_risk
        at.append(float(u))
        surv.append(s)
    return np.array(at), np.array(surv)


def km_median(times: Sequence[float], finished: Sequence[bool]) -> float:
    """The Kaplan-Meier median time to finish; NaN when fewer than half are seen to finish."""
    at, surv = kaplan_meier(times, finished)
    hit = np.nonzero(surv <= 0.5)[0]
    return float(at[hit[0]]) if hit.size else math.nan


def restricted_mean(times: Sequence[float], finished: Sequence[bool], tau: float) -> float:
    """Mean time to finish restricted to ``tau`` (the area under S from 0 to tau)."""
    at, surv = kaplan_meier(times, finished)
    edges = np.append(np.clip(at, 0.0, tau), tau)
    return float(np.sum(surv * np.diff(edges)))


def _noise(rng: np.random.Generator, draw: str, shape: tuple[int, ...]) -> np.ndarray:
    if draw == "normal":
        return rng.standard_normal(shape)
    if draw == "t3":  # heavy-tailed
        return rng.standard_t(3, shape)
    if draw == "lognormal":  # skewed, centred: the known weak spot of t (documented)
        return rng.lognormal(0.0, 1.0, shape) - math.exp(0.5)
    raise ValueError(f"unknown draw {draw!r}")


def coverage(
    rng: np.random.Generator, draw: str, n: int, reps: int, level: float = 0.95
) -> tuple[float, float]:
    """Shares of ``reps`` synthetic paired studies of ``n`` seeds whose t intervals cover the
    truth: (the physics side's mean effect, the paired difference physics - grid). Per seed: a
    term both sides share (same map, same devils), a normal grid noise, and a physics noise
    drawn from ``draw`` ("normal", "t3" or "lognormal")."""
    grid_effect, physics_effect = 1.0, 0.7
    shared = 0.5 * rng.standard_normal((reps, n))
    grid = grid_effect + shared + 0.5 * rng.standard_normal((reps, n))
    physics = physics_effect + shared + _noise(rng, draw, (reps, n))
    t = stats.t.ppf(0.5 + level / 2, n - 1)

    def covered(x: np.ndarray, truth: float) -> float:
        se = x.std(axis=1, ddof=1) / math.sqrt(n)
        return float(np.mean(np.abs(x.mean(axis=1) - truth) <= t * se))

    return covered(physics, physics_effect), covered(physics - grid, physics_effect - grid_effect)
