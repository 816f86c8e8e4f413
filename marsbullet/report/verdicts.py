"""Paired verdicts: does a finding seen on the grid body hold on the physics body?

Each finding is measured per seed on both bodies as an *effect* signed so that a positive value
is the direction the paper reports (e.g. base-station minus rendezvous moves per cell). A
finding may have several components (e.g. one per robot count) — an ``(n_seeds, n_components)``
array per body, paired by row (the same seed: same map, devils and start points) — and an
aggregate over the components of the per-component means: ``min`` for "at every robot count",
``mean`` otherwise.

The rule (docs/validation.md), with percentile-bootstrap 95 % intervals over paired seeds
(rows resampled together for both bodies, :data:`N_BOOT` resamples, a fixed generator):

* G, P: the aggregate effect on grid and physics; D = P - G, its interval from the same
  resamples. s = the sign of G when the grid's interval excludes 0, else +1 (the paper's
  direction): the sign of an effect the grid cannot tell from 0 is noise, and a verdict must
  not flip with it.
* ``reverses``: P's interval excludes 0 with the sign -s;
* ``weakens``: P's interval excludes 0 with the sign s, but D's interval excludes 0 with the
  sign -s and |D| >= |G| / 2 (significantly, and substantially, smaller);
* ``holds``: P's interval excludes 0 with the sign s otherwise;
* ``inconclusive``: anything else (P's interval includes 0).

The grid's own interval is reported beside it (``grid_ci_low``/``grid_ci_high``, and
:func:`grid_alone`): a finding the grid itself does not show significantly is flagged there.
"""

from __future__ import annotations

import warnings
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Literal

import numpy as np

N_BOOT = 2000
LEVEL = 0.95
VERDICTS = ("holds", "weakens", "reverses", "inconclusive")


@dataclass(frozen=True)
class Verdict:
    finding: str
    grid_effect: float
    physics_effect: float
    paired_difference: float
    ci_low: float  # of the paired difference
    ci_high: float
    physics_ci_low: float
    physics_ci_high: float
    grid_ci_low: float
    grid_ci_high: float
    n_seeds: int
    verdict: str
    description: str = ""
    # what the two sides are (figures): the grid and physics bodies, or two radio models
    labels: tuple[str, str] = ("grid", "physics")

    def row(self) -> dict[str, object]:
        out: dict[str, object] = {"finding": self.finding}
        for k in (
            "grid_effect",
            "physics_effect",
            "paired_difference",
            "ci_low",
            "ci_high",
        ):
            out[k] = round(float(getattr(self, k)), 4)
        out["verdict"] = self.verdict
        for k in ("physics_ci_low", "physics_ci_high", "grid_ci_low", "grid_ci_high"):
            out[k] = round(float(getattr(self, k)), 4)
        out["n_seeds"] = self.n_seeds
        out["description"] = self.description
        return out


def _aggregate(values: np.ndarray, how: str) -> np.ndarray:
    """(..., seeds, components) -> (...,): ``how`` over components of the means over seeds."""
    with warnings.catch_warnings():  # a resample may draw only seeds missing a component
        warnings.simplefilter("ignore", RuntimeWarning)
        means = np.nanmean(values, axis=-2)
    return means.min(axis=-1) if how == "min" else means.mean(axis=-1)


def _excludes_zero(lo: float, hi: float) -> int:
    """+1 / -1 when the interval lies above / below 0, else 0."""
    return 1 if lo > 0 else -1 if hi < 0 else 0


def decide(
    g: float,
    ci_p: tuple[float, float],
    d: float,
    ci_d: tuple[float, float],
    ci_g: tuple[float, float],
) -> str:
    """The verdict from the effects and intervals (module docstring)."""
    s = _excludes_zero(*ci_g) or 1  # a grid effect indistinguishable from 0: the paper's sign
    p_sign = _excludes_zero(*ci_p)
    if p_sign == 0:
        return "inconclusive"
    if p_sign == -s:
        return "reverses"
    if _excludes_zero(*ci_d) == -s and abs(d) >= abs(g) / 2:
        return "weakens"
    return "holds"


def paired_verdict(
    finding: str,
    grid: Sequence | np.ndarray,
    physics: Sequence | np.ndarray,
    how: Literal["mean", "min"] = "mean",
    description: str = "",
    seed: int = 0,
    n_boot: int = N_BOOT,
    labels: tuple[str, str] = ("grid", "physics"),
) -> Verdict:
    """Bootstrap verdict for one finding; ``grid``/``physics``: (seeds,) or (seeds, components)
    effects, row i of both from the same seed (``grid`` is the reference side, ``labels``
    names both sides)."""
    g = np.asarray(grid, dtype=float)
    p = np.asarray(physics, dtype=float)
    g, p = (a.reshape(len(a), -1) for a in (g, p))
    if g.shape != p.shape or len(g) < 2:
        raise ValueError(f"need paired effects of >= 2 seeds, got {g.shape} and {p.shape}")
    # paired: a value missing on one body (NaN, e.g. no finish time) is left out on both
    missing = np.isnan(g) | np.isnan(p)
    g, p = np.where(missing, np.nan, g), np.where(missing, np.nan, p)
    keep = ~missing.all(axis=1)  # a seed with no value left on either body
    g, p = g[keep], p[keep]
    n = len(g)
    rng = np.random.default_rng(seed)
    idx = rng.integers(0, n, size=(n_boot, n))
    gb, pb = _aggregate(g[idx], how), _aggregate(p[idx], how)
    db = pb - gb
    a = (1 - LEVEL) / 2
    q = (100 * a, 100 * (1 - a))
    G, P = float(_aggregate(g, how)), float(_aggregate(p, how))
    D = P - G
    ci_g = tuple(float(v) for v in np.nanpercentile(gb, q))
    ci_p = tuple(float(v) for v in np.nanpercentile(pb, q))
    ci_d = tuple(float(v) for v in np.nanpercentile(db, q))
    return Verdict(
        finding,
        G,
        P,
        D,
        ci_d[0],
        ci_d[1],
        ci_p[0],
        ci_p[1],
        ci_g[0],
        ci_g[1],
        n,
        decide(G, ci_p, D, ci_d, ci_g),
        description,
        labels,
    )


def grid_alone(v: Verdict) -> str:
    """What the grid (the reference side) shows on its own, by its own 95 % interval: the
    verdict only says whether physics agrees with it, not whether the paper is reproduced."""
    if v.grid_ci_low > 0:
        return "the paper's finding"
    if v.grid_ci_high < 0:
        return "the opposite"
    return "not significant"


def verdicts_markdown(verdicts: Sequence[Verdict], title: str = "Paired verdicts") -> str:
    cols = ["finding", "grid_effect", "physics_effect", "paired_difference", "ci_low"]
    cols += ["ci_high", "verdict", "grid alone", "n_seeds", "description"]
    lines = [f"### {title}", "", "| " + " | ".join(cols) + " |", "|" + "---|" * len(cols)]
    for v in verdicts:
        r = {**v.row(), "grid alone": grid_alone(v)}
        cells = [f"{r[c]:.3g}" if isinstance(r[c], float) else str(r[c]) for c in cols]
        lines.append("| " + " | ".join(cells) + " |")
    return "\n".join(lines) + "\n"
