"""Paired verdicts: does a finding seen on the grid body hold on the physics body?

The rule is the analysis plan of docs/validation.md (constants: ``marsbullet.studies.plan``,
passed in by the study; this module imports nothing of the simulation). Per *component* of a
finding (one robot count, say), per seed and per side (grid, physics; or two radio models):
the effect e, signed so that > 0 is the paper's direction, and the relative effect r = e / b,
b the side's own baseline in that seed. Paired Student t tests on r:

* direction: H0 mean(r_physics) = 0 (two-sided);
* equivalence (TOST): H0 |mean(r_physics)| >= margin;
* weakening: H0 mean(r_physics - r_grid) >= -margin;
* non-inferiority: H0 mean(r_physics - r_grid) <= -margin (the effect kept its size).

Beside each t test of direction and non-inferiority (and the grid's direction) a Wilcoxon
signed-rank test on the same differences; its decision is reported and flagged where it
differs from the t test's (``rank_disagrees``), the verdict stays the t test's.

Each question is Holm-adjusted across every component of the report (:func:`adjust`). The
physics verdict is the first that applies: ``vanishes`` (equivalent to 0), ``reverses``
(direction, r < 0), ``weakens`` (direction, r > 0, and weakening), ``holds`` (direction,
r > 0, and non-inferior), ``holds in direction`` (direction, r > 0, neither), else
``inconclusive``; the grid side gets its own by the same rule without ``weakens`` and the
pair's non-inferiority (it is the reference: ``holds`` there is direction). A finding's row
(:func:`finding_rows`) is its components' common verdict, or ``mixed`` listing them:
components are never averaged into one test.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, field, replace

import numpy as np

from marsbullet.report import inference

VERDICTS = ("holds", "holds in direction", "weakens", "vanishes", "reverses", "inconclusive")


@dataclass(frozen=True)
class Side:
    """One side's effect of one component: absolute and relative, 95 % t intervals."""

    effect: float
    low: float
    high: float
    baseline: float  # mean over the seeds used
    relative: float
    rel_low: float
    rel_high: float


def _side(e: np.ndarray, b: np.ndarray, level: float) -> Side:
    m, lo, hi = inference.t_interval(e, level)
    rm, rlo, rhi = inference.t_interval(e / b, level)
    return Side(m, lo, hi, float(np.mean(b)) if b.size else math.nan, rm, rlo, rhi)


@dataclass(frozen=True)
class Component:
    """One component's paired result; the p-values raw until :func:`adjust` sets the
    Holm-adjusted ones and the verdicts."""

    finding: str
    component: str  # e.g. "robots=3", "strategy=base", "all"
    labels: tuple[str, str]
    n: int  # seeds used (complete on both sides)
    runs_used: int
    runs_design: int
    left_out: str  # which runs were left out and why ("" when none)
    margin: float
    grid: Side
    physics: Side
    difference: float  # mean relative difference r_physics - r_grid
    diff_low: float
    diff_high: float
    p_direction: float
    p_equivalence: float
    p_weakening: float
    p_grid_direction: float
    p_grid_equivalence: float
    p_noninferiority: float = math.nan
    p_rank_direction: float = math.nan  # Wilcoxon signed-rank beside the t tests
    p_rank_noninferiority: float = math.nan
    p_rank_grid_direction: float = math.nan
    adjusted: dict[str, float] = field(default_factory=dict)
    verdict: str = "inconclusive"
    grid_verdict: str = "inconclusive"
    rank_disagrees: str = ""  # the questions whose rank-test decision differs from the t's

    def row(self) -> dict[str, object]:
        out: dict[str, object] = {
            "finding": self.finding,
            "component": self.component,
            "verdict": self.verdict,
            "grid_verdict": self.grid_verdict,
            "n_seeds": self.n,
            "runs_used": self.runs_used,
            "runs_design": self.runs_design,
        }
        for name, s in (("grid", self.grid), ("physics", self.physics)):
            for k in ("effect", "low", "high", "baseline", "relative", "rel_low", "rel_high"):
                out[f"{name}_{k}"] = _round(getattr(s, k))
        out["rel_difference"] = _round(self.difference)
        out["rel_diff_low"] = _round(self.diff_low)
        out["rel_diff_high"] = _round(self.diff_high)
        out["margin"] = self.margin
        for k, v in self.adjusted.items():
            out[f"p_{k}_holm"] = _round(v, 6)
        out["rank_disagrees"] = self.rank_disagrees
        out["labels"] = " / ".join(self.labels)
        out["left_out"] = self.left_out
        return out


def _round(v: float, digits: int = 4) -> float:
    return round(float(v), digits) if v is not None and math.isfinite(v) else math.nan


def component(
    finding: str,
    name: str,
    grid: tuple[Sequence[float], Sequence[float]],
    physics: tuple[Sequence[float], Sequence[float]],
    *,
    margin: float,
    level: float,
    runs_used: int = 0,
    runs_design: int = 0,
    left_out: str = "",
    labels: tuple[str, str] = ("grid", "physics"),
) -> Component:
    """One component from its paired per-seed (effects, baselines) on both sides; row i of
    every array is the same seed, already complete on both sides (the caller leaves out and
    names the seeds that are not)."""
    ge, gb, pe, pb = (np.asarray(a, dtype=float).ravel() for a in (*grid, *physics))
    if not ge.size == gb.size == pe.size == pb.size:
        raise ValueError(f"{finding} {name}: the sides must pair seed by seed")
    rg, rp = ge / gb, pe / pb
    d, dlo, dhi = inference.t_interval(rp - rg, level)
    return Component(
        finding,
        name,
        labels,
        int(ge.size),
        runs_used,
        runs_design,
        left_out,
        margin,
        _side(ge, gb, level),
        _side(pe, pb, level),
        d,
        dlo,
        dhi,
        inference.p_two_sided(rp),
        inference.p_equivalent(rp, margin),
        inference.p_below(rp - rg, -margin),
        inference.p_two_sided(rg),
        inference.p_equivalent(rg, margin),
        p_noninferiority=inference.p_above(rp - rg, -margin),
        p_rank_direction=inference.w_two_sided(rp),
        p_rank_noninferiority=inference.w_above(rp - rg, -margin),
        p_rank_grid_direction=inference.w_two_sided(rg),
    )


def decide(
    relative: float,
    direction: bool,
    equivalent: bool,
    weaker: bool | None = None,
    noninferior: bool = False,
) -> str:
    """The verdict from the adjusted decisions (``weaker`` None: the reference side's own
    rule, where ``holds`` is direction alone)."""
    if equivalent:
        return "vanishes"
    if direction and relative < 0:
        return "reverses"
    if direction and relative > 0:
        if weaker is None:
            return "holds"
        if weaker:
            return "weakens"
        return "holds" if noninferior else "holds in direction"
    return "inconclusive"


QUESTIONS = (
    "direction",
    "equivalence",
    "weakening",
    "noninferiority",
    "grid_direction",
    "grid_equivalence",
)
#: The rank tests beside the t tests: (rank question, the t question it shadows).
RANK_QUESTIONS = (
    ("rank_direction", "direction"),
    ("rank_noninferiority", "noninferiority"),
    ("rank_grid_direction", "grid_direction"),
)


def adjust(components: Sequence[Component], alpha: float) -> list[Component]:
    """Holm across all ``components`` (one report), each question (t and rank tests alike) its
    own family; returns the components with adjusted p-values, verdicts and the questions
    where the rank test decides otherwise than the t test."""
    if not components:
        return []
    names = QUESTIONS + tuple(r for r, _ in RANK_QUESTIONS)
    adj = {q: inference.holm([getattr(c, f"p_{q}") for c in components]) for q in names}
    out = []
    for i, c in enumerate(components):
        a = {q: adj[q][i] for q in names}
        differ = [t for r, t in RANK_QUESTIONS if (a[r] < alpha) != (a[t] < alpha)]
        out.append(
            replace(
                c,
                adjusted=a,
                verdict=decide(
                    c.physics.relative,
                    a["direction"] < alpha,
                    a["equivalence"] < alpha,
                    a["weakening"] < alpha,
                    a["noninferiority"] < alpha,
                ),
                grid_verdict=decide(
                    c.grid.relative, a["grid_direction"] < alpha, a["grid_equivalence"] < alpha
                ),
                rank_disagrees=", ".join(differ),
            )
        )
    return out


def _summary(verdicts: Sequence[tuple[str, str]]) -> str:
    """The common verdict, or ``mixed: holds (robots 2-5), inconclusive (robots 1)``."""
    by: dict[str, list[str]] = {}
    for c, v in verdicts:
        by.setdefault(v, []).append(c)
    if len(by) == 1:
        return next(iter(by))
    parts = []
    for v, cs in by.items():
        kind = cs[0].split("=")[0]
        values = [c.split("=")[-1] for c in cs]
        if all(x.isdigit() for x in values) and len(values) > 2:
            nums = sorted(int(x) for x in values)
            if nums == list(range(nums[0], nums[-1] + 1)):
                values = [f"{nums[0]}-{nums[-1]}"]
        parts.append(f"{v} ({kind} {', '.join(values)})")
    return "mixed: " + ", ".join(parts)


def finding_rows(components: Sequence[Component], over: dict[str, str]) -> list[dict]:
    """One row per finding: its components' common verdict or ``mixed`` (listed); the
    aggregate effect (``over``: every -> min, mean -> mean over components) only when every
    component's effect has one sign on both sides — otherwise none: never averaged."""
    by: dict[str, list[Component]] = {}
    for c in components:
        by.setdefault(c.finding, []).append(c)
    rows = []
    for finding, cs in by.items():
        signs = {np.sign(c.grid.effect) for c in cs} | {np.sign(c.physics.effect) for c in cs}
        agree = len(signs) == 1 and all(math.isfinite(c.physics.effect) for c in cs)
        how = over.get(finding, "mean")
        agg = min if how == "every" else (lambda v: float(np.mean(v)))
        rows.append(
            {
                "finding": finding,
                "verdict": _summary([(c.component, c.verdict) for c in cs]),
                "grid_verdict": _summary([(c.component, c.grid_verdict) for c in cs]),
                "components": len(cs),
                "n_seeds": ", ".join(f"{c.component}: {c.n}" for c in cs),
                "runs_used": sum(c.runs_used for c in cs),
                "runs_design": sum(c.runs_design for c in cs),
                "over": how,
                "grid_effect": _round(agg([c.grid.effect for c in cs])) if agree else math.nan,
                "physics_effect": (
                    _round(agg([c.physics.effect for c in cs])) if agree else math.nan
                ),
                "left_out": "; ".join(f"{c.component}: {c.left_out}" for c in cs if c.left_out),
            }
        )
    return rows


def _fmt(v: float, digits: int = 3) -> str:
    """3 significant digits, thousands written out (2,724 rather than 2.72e+03)."""
    if v is None or not math.isfinite(v):
        return "–"
    return f"{v:,.0f}" if abs(v) >= 10**digits else f"{v:.{digits}g}"


def _ci(lo: float, hi: float, digits: int = 3) -> str:
    if not (math.isfinite(lo) and math.isfinite(hi)):
        return ""
    return f"[{_fmt(lo, digits)}, {_fmt(hi, digits)}]"


def rank_cell(c: Component) -> str:
    """The rank test's column: agrees with the t tests, or which decisions it changes."""
    if not any(r in c.adjusted for r, _ in RANK_QUESTIONS):
        return "–"  # written before the rank test was part of the plan
    return f"differs: {c.rank_disagrees}" if c.rank_disagrees else "agrees"


def components_markdown(components: Sequence[Component], title: str, post_hoc: bool = False) -> str:
    """Every component: both sides' effects (absolute and relative, 95 % t intervals), the
    relative difference, the verdicts, the rank test beside the t tests and the seeds used.
    ``post_hoc``: the verdicts were made after the data (labelled so on every row)."""
    head = [
        "finding",
        "component",
        "sides",
        "n",
        "reference effect [95 % CI]",
        "relative",
        "physics effect [95 % CI]",
        "relative",
        "difference (relative)",
        "reference alone",
        "verdict",
        "rank test",
    ]
    lines = [f"### {title}", "", "| " + " | ".join(head) + " |", "|" + "---|" * len(head)]
    for c in components:
        g, p = c.grid, c.physics
        cells = [
            c.finding,
            c.component,
            " / ".join(c.labels),
            f"{c.n} ({c.runs_used} of {c.runs_design} runs)",
            f"{_fmt(g.effect)} {_ci(g.low, g.high)}",
            f"{_fmt(g.relative, 2)} {_ci(g.rel_low, g.rel_high, 2)}",
            f"{_fmt(p.effect)} {_ci(p.low, p.high)}",
            f"{_fmt(p.relative, 2)} {_ci(p.rel_low, p.rel_high, 2)}",
            f"{_fmt(c.difference, 2)} {_ci(c.diff_low, c.diff_high, 2)}",
            c.grid_verdict,
            f"**{c.verdict}**" + (" (post hoc)" if post_hoc else ""),
            rank_cell(c),
        ]
        lines.append("| " + " | ".join(cells) + " |")
    left = [c for c in components if c.left_out]
    if left:
        lines += ["", "Left out (on both sides of the pair):", ""]
        lines += [f"* {c.finding} {c.component}: {c.left_out}" for c in left]
    return "\n".join(lines) + "\n"


def from_row(row: dict[str, str]) -> Component:
    """A component back from its ``verdicts.csv`` row (the docs are generated from the CSV)."""

    def f(key: str) -> float:
        v = row.get(key, "")
        return math.nan if v in ("", None) else float(v)

    def side(name: str) -> Side:
        keys = ("effect", "low", "high", "baseline", "relative", "rel_low", "rel_high")
        return Side(*(f(f"{name}_{k}") for k in keys))

    names = QUESTIONS + tuple(r for r, _ in RANK_QUESTIONS)
    adjusted = {q: f(f"p_{q}_holm") for q in names if f"p_{q}_holm" in row}
    raw = {f"p_{q}": adjusted.get(q, math.nan) for q in names}
    return Component(
        row["finding"],
        row["component"],
        tuple(row["labels"].split(" / ")),  # type: ignore[arg-type]
        int(row["n_seeds"]),
        int(row["runs_used"]),
        int(row["runs_design"]),
        row["left_out"],
        f("margin"),
        side("grid"),
        side("physics"),
        f("rel_difference"),
        f("rel_diff_low"),
        f("rel_diff_high"),
        **raw,
        adjusted=adjusted,
        verdict=row["verdict"],
        grid_verdict=row["grid_verdict"],
        rank_disagrees=row.get("rank_disagrees", ""),
    )
