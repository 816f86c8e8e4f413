"""The analysis plan of the paired validation study: the one place its constants live.

``docs/validation.md`` ("Analysis plan") states the same plan as tables, and
``tests/report/test_plan.py`` parses those tables and checks them against this module, so the
plan the docs declare is the plan the code runs. The plan was fixed (committed) before any
verdict was re-computed under it; change it only with a note in the docs saying why.

Version 2 (fixed before the 20-seed run of the full design): ``holds`` needs non-inferiority
beside the direction (else ``holds in direction``), a Wilcoxon signed-rank test beside every
paired t, F1/F2 in path length (cell sizes) on both bodies, and verdicts of folders made before
it labelled post hoc.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Literal

#: The plan's version; a folder whose ``summary.json`` records an older one (or none: made
#: before versions were recorded) has its verdicts labelled post hoc (:func:`post_hoc`).
VERSION = 2
#: Family-wise error rate of each family of tests, and the two-sided level of every interval.
ALPHA = 0.05
LEVEL = 0.95
#: Per component: a paired Student t on the per-seed effects (docs: why not a bootstrap or a
#: sign-flip permutation test at n = 5).
TEST = "paired t"
#: Beside every paired t (direction, non-inferiority, the reference's direction): a rank test on
#: the same per-seed values, reported and flagged where its decision differs (F4's per-seed
#: effects are strongly skewed); the verdict stays the t test's.
RANK_TEST = "wilcoxon signed-rank"
#: Across every component of every finding of one report, per question (direction,
#: equivalence, weakening): Holm's step-down.
CORRECTION = "holm"
#: Seeds per configuration of the full design (the paper's 20) and of ``--quick``.
SEEDS = {"exploration": 20, "anomaly": 20, "terrain": 20}
QUICK_SEEDS = 3
#: Robot counts of each sweep, full design and ``--quick``.
ROBOTS = {"exploration": (1, 2, 3, 4, 5), "anomaly": (2, 5), "terrain": (3, 5)}
QUICK_ROBOTS = {"exploration": (1, 3), "anomaly": (2, 5), "terrain": (3,)}
#: Interval of a completion probability (exact: never below its nominal coverage).
COMPLETION_CI = "clopper-pearson"
#: Time to finish, stalled runs censored at their last step: Kaplan-Meier median and the
#: mean restricted to the smaller of the two sides' longest observed times.
TIME_TO_FINISH = "kaplan-meier median, restricted mean"

Over = Literal["every", "mean", "single"]


@dataclass(frozen=True)
class FindingPlan:
    """One finding: the per-seed effect (signed, > 0 = the paper's direction), the baseline it
    is divided by for the relative effect (each side's own), its components, and its margin."""

    key: str
    claim: str
    sweep: str  # exploration | anomaly | terrain
    metric: str  # the per-run metric (runs.csv column)
    effect: str
    baseline: str
    components: str  # what a component is: robots | strategy | none
    over: Over  # how the paper states it over components (the finding row summarises)
    margin: float  # equivalence margin, relative to each side's own baseline
    # the two sides compared: the grid body (the reference) and the physics body, or for the
    # terrain rows two radio models on the physics body
    sides: tuple[str, str] = ("grid", "physics")
    # only runs that finished the mission count (moves, steps and data of a run that stalled
    # cover only the start of the map)
    needs_completed: bool = True
    # the metric a folder made before ``metric`` was recorded is judged by instead (named in
    # every row that uses it); "" none
    fallback: str = ""


RADIOS = ("range only", "line of sight")
MARGIN = 0.10  # docs: the grid's own distance from the paper's Table I is ~10 %

FINDINGS: tuple[FindingPlan, ...] = (
    FindingPlan(
        "F1",
        "rendezvous needs fewer moves per cell at every robot count",
        "exploration",
        "path_per_cell",
        "base - rendezvous",
        "base",
        "robots",
        "every",
        MARGIN,
        fallback="moves_per_cell",
    ),
    FindingPlan(
        "F2",
        "moves per cell fall as robots are added",
        "exploration",
        "path_per_cell",
        "fewest - most robots",
        "fewest robots",
        "strategy",
        "every",
        MARGIN,
        fallback="moves_per_cell",
    ),
    FindingPlan(
        "F3",
        "rendezvous finishes sooner",
        "exploration",
        "steps",
        "base - rendezvous",
        "base",
        "robots",
        "mean",
        MARGIN,
    ),
    FindingPlan(
        "F4",
        "rendezvous keeps less unique data at risk",
        "exploration",
        "mean_unique",
        "base - rendezvous",
        "base",
        "robots >= 2",
        "mean",
        MARGIN,
    ),
    FindingPlan(
        "F5",
        "sharing speeds up convergence",
        "anomaly",
        "error_mean",
        "not shared - shared",
        "not shared",
        "robots",
        "every",
        MARGIN,
        needs_completed=False,
    ),
    FindingPlan(
        "F6",
        "early in a run the shared error is larger",
        "anomaly",
        "error_early",
        "shared - not shared",
        "not shared",
        "robots",
        "mean",
        MARGIN,
        needs_completed=False,
    ),
    FindingPlan(
        "F7",
        "five robots extend the benefit of sharing",
        "anomaly",
        "error_mean",
        "F5 with most - with fewest robots",
        "not shared, fewest robots",
        "none",
        "single",
        MARGIN,
        needs_completed=False,
    ),
    FindingPlan(
        "T1",
        "rendezvous needs fewer moves per cell, radios needing line of sight",
        "terrain",
        "moves_per_cell",
        "base - rendezvous",
        "base",
        "robots",
        "every",
        MARGIN,
        sides=RADIOS,
    ),
    FindingPlan(
        "T2",
        "rendezvous finishes sooner, radios needing line of sight",
        "terrain",
        "steps",
        "base - rendezvous",
        "base",
        "robots",
        "mean",
        MARGIN,
        sides=RADIOS,
    ),
    FindingPlan(
        "T3",
        "rendezvous keeps less unique data at risk, radios needing line of sight",
        "terrain",
        "mean_unique",
        "base - rendezvous",
        "base",
        "robots",
        "mean",
        MARGIN,
        sides=RADIOS,
    ),
    FindingPlan(
        "T4",
        "as T3, the request link alone by range",
        "terrain",
        "mean_unique",
        "base - rendezvous",
        "base",
        "robots",
        "mean",
        MARGIN,
        sides=("requests by range", "line of sight"),
    ),
)

#: Anomaly findings are evaluated on each map: rows "F5 (flat)", "F5 (rugged)", ...
ANOMALY_MAPS = ("flat", "rugged")


def post_hoc(summary: dict) -> bool:
    """Were a folder's runs made before this version of the plan (its ``summary.json``)?"""
    return int(summary.get("plan_version", 1)) < VERSION


def finding(key: str) -> FindingPlan:
    """The plan of finding ``key`` (``"F5 (flat)"`` -> F5's)."""
    base = key.split(" ")[0]
    for f in FINDINGS:
        if f.key == base:
            return f
    raise KeyError(key)
