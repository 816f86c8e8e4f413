"""The verdict rule of the analysis plan on synthetic paired data (docs/validation.md)."""

import dataclasses
import math

import numpy as np
import pytest

from marsbullet.report.verdicts import (
    adjust,
    component,
    components_markdown,
    decide,
    finding_rows,
    from_row,
)

MARGIN, LEVEL, ALPHA = 0.10, 0.95, 0.05


def _comp(grid_rel, phys_rel, n=10, sd=0.02, seed=1, name="robots=3", finding="F"):
    """A component whose relative effects on both sides are about ``grid_rel``/``phys_rel``
    (baseline 10 on the grid, 15 on physics: physics inflates every number)."""
    rng = np.random.default_rng(seed)
    shared = sd * rng.standard_normal(n)
    g = grid_rel + shared + sd * rng.standard_normal(n)
    p = phys_rel + shared + sd * rng.standard_normal(n)
    gb, pb = np.full(n, 10.0), np.full(n, 15.0)
    return component(finding, name, (g * gb, gb), (p * pb, pb), margin=MARGIN, level=LEVEL)


def _verdict(*args, **kw):
    (c,) = adjust([_comp(*args, **kw)], ALPHA)
    return c


def test_the_same_relative_effect_holds_though_physics_inflates_the_numbers():
    c = _verdict(0.3, 0.3)
    assert c.verdict == "holds" and c.grid_verdict == "holds"
    assert c.physics.effect == pytest.approx(1.5 * c.grid.effect, rel=0.1)  # absolute: larger
    assert abs(c.difference) < 0.05  # relative: the same


def test_a_sign_flip_reverses_and_noise_is_inconclusive():
    assert _verdict(0.3, -0.3).verdict == "reverses"
    assert _verdict(0.3, 0.0, sd=1.0).verdict == "inconclusive"


def test_an_effect_within_the_margin_vanishes():
    c = _verdict(0.3, 0.01, n=20, sd=0.02)
    assert c.verdict == "vanishes" and c.grid_verdict == "holds"


def test_a_much_smaller_effect_of_the_same_sign_weakens():
    assert _verdict(0.5, 0.2, n=10, sd=0.01).verdict == "weakens"
    assert _verdict(0.5, 0.45, n=10, sd=0.01).verdict == "holds"  # within the margin


def test_the_papers_direction_is_the_reference_for_both_sides():
    # both bodies show the opposite of the paper (F6): both read "reverses", not "holds"
    c = _verdict(-0.3, -0.3)
    assert c.verdict == "reverses" and c.grid_verdict == "reverses"


def test_decide_order():
    assert decide(0.01, True, True, False) == "vanishes"  # equivalence first
    assert decide(-0.3, True, False, False) == "reverses"
    assert decide(0.3, True, False, True) == "weakens"
    assert decide(0.3, True, False) == "holds"  # the grid's own rule: no weakens
    assert decide(0.3, False, False, True) == "inconclusive"


def test_holm_across_components_makes_a_borderline_component_inconclusive():
    # alone its p is below 0.05; beside 20 other components Holm asks for 0.05 / 21
    rng = np.random.default_rng(4)
    n = 6
    z = rng.standard_normal(n)
    p = 0.25 + 0.25 * math.sqrt(n) / 3 * (z - z.mean()) / z.std(ddof=1)  # t = 3 exactly
    b = np.ones(n)
    one = component("F", "c", (p, b), (p, b), margin=MARGIN, level=LEVEL)
    assert one.p_direction < 0.05 and adjust([one], ALPHA)[0].verdict == "holds"
    nulls = [
        component("G", f"c{i}", (b, b), (rng.normal(0, 1, n), b), margin=MARGIN, level=LEVEL)
        for i in range(20)
    ]
    assert adjust([one, *nulls], ALPHA)[0].verdict == "inconclusive"


def test_fewer_than_two_seeds_is_inconclusive_and_says_n():
    (c,) = adjust(
        [component("F", "robots=1", ([1.0], [2.0]), ([1.0], [2.0]), margin=MARGIN, level=LEVEL)],
        ALPHA,
    )
    assert c.verdict == "inconclusive" and c.n == 1 and math.isnan(c.physics.low)
    (c,) = adjust([component("F", "x", ([], []), ([], []), margin=MARGIN, level=LEVEL)], ALPHA)
    assert c.verdict == "inconclusive" and c.n == 0


def test_components_that_disagree_are_reported_per_component_not_averaged():
    # F4 on the grid: +52 at 2 robots, about -3 at 3 and 5
    comps = adjust(
        [
            _comp(0.5, 0.5, name="robots=2", finding="F4"),
            _comp(-0.03, -0.03, sd=0.05, name="robots=3", finding="F4"),
            _comp(-0.03, -0.03, sd=0.05, name="robots=5", finding="F4", seed=2),
        ],
        ALPHA,
    )
    (row,) = finding_rows(comps, {"F4": "mean"})
    assert row["verdict"].startswith("mixed: holds (robots 2)")
    assert math.isnan(row["grid_effect"]) and math.isnan(row["physics_effect"])  # no average
    assert row["n_seeds"] == "robots=2: 10, robots=3: 10, robots=5: 10"
    agree = finding_rows(adjust([_comp(0.3, 0.3), _comp(0.4, 0.4, seed=3)], ALPHA), {"F": "every"})
    assert agree[0]["verdict"] == "holds" and agree[0]["grid_effect"] == pytest.approx(3.0, 0.1)


def test_a_component_survives_its_csv_row_and_the_table_names_left_out_runs():
    c = adjust([_comp(0.3, 0.3)], ALPHA)[0]
    c = component(
        "F1", "robots=1", (c.grid.effect * np.ones(3), np.ones(3)),
        (np.array([1.0, 1.1, 0.9]), np.ones(3)), margin=MARGIN, level=LEVEL,
        runs_used=12, runs_design=20, left_out="physics, base, 1 robot stalled (seeds 2-3)",
    )  # fmt: skip
    (c,) = adjust([c], ALPHA)
    row = {k: "" if isinstance(v, float) and math.isnan(v) else str(v) for k, v in c.row().items()}
    back = from_row(row)
    assert back.verdict == c.verdict and back.n == 3 and back.left_out == c.left_out
    md = components_markdown([back], "T")
    assert "3 (12 of 20 runs)" in md and "stalled (seeds 2-3)" in md


# ---------------------------------------------------------------- the plan at its margins
def _exact(mean: float, sd: float, n: int, seed: int = 0) -> np.ndarray:
    """n values with exactly this mean and sample standard deviation."""
    z = np.random.default_rng(seed).standard_normal(n)
    return mean + sd * (z - z.mean()) / z.std(ddof=1)


def _paired(difference: float, se: float, n: int = 10, grid_rel: float = 0.5):
    """A component whose relative difference r_physics - r_grid has exactly this mean and
    standard error (baselines 1), the grid's effect strong and clear of the margin."""
    rg = _exact(grid_rel, 0.01, n, seed=1)
    rp = rg + _exact(difference, se * math.sqrt(n), n, seed=2)
    b = np.ones(n)
    return component("F", "robots=3", (rg, b), (rp, b), margin=MARGIN, level=LEVEL)


@pytest.mark.parametrize(
    ("ses_from_margin", "verdict"),
    [
        (+1.0, "holds in direction"),  # within 1 SE above -margin: size not shown
        (-1.0, "holds in direction"),  # 1 SE below -margin: weakening not shown either
        (+4.0, "holds"),  # non-inferiority shown
        (-4.0, "weakens"),  # weakening shown
    ],
)
def test_holds_needs_non_inferiority_at_the_margin(ses_from_margin, verdict):
    se = 0.02
    c = _paired(-MARGIN + ses_from_margin * se, se)
    assert c.difference == pytest.approx(-MARGIN + ses_from_margin * se)
    (c,) = adjust([c], ALPHA)
    assert c.adjusted["direction"] < ALPHA  # the direction is never in doubt here
    assert c.verdict == verdict


def test_direction_p_just_under_and_over_alpha_after_holm():
    # two components each time: Holm doubles the smaller raw p
    n, df = 10, 9
    from scipy import stats

    def at_raw_p(p: float, name: str):
        t = stats.t.isf(p / 2, df)
        r = _exact(0.5, 0.5 * math.sqrt(n) / t, n, seed=3)  # mean / SE = t exactly
        b = np.ones(n)
        return component("F", name, (r, b), (r, b), margin=MARGIN, level=LEVEL)

    null = component(
        "F", "null", (np.ones(n), np.ones(n)), (_exact(0.0, 1.0, n), np.ones(n)),
        margin=MARGIN, level=LEVEL,
    )  # fmt: skip
    under, _ = adjust([at_raw_p(0.024, "under"), null], ALPHA)
    over, _ = adjust([at_raw_p(0.026, "over"), null], ALPHA)
    assert under.p_direction == pytest.approx(0.024) and over.p_direction == pytest.approx(0.026)
    assert under.adjusted["direction"] == pytest.approx(0.048)
    assert over.adjusted["direction"] == pytest.approx(0.052)
    assert under.verdict == "holds"  # identical sides: non-inferior
    assert over.verdict == "inconclusive"  # raw 0.026 < 0.05 would have held without Holm


def test_equivalence_and_direction_both_significant_reads_vanishes():
    n = 20
    rg, rp, b = _exact(0.3, 0.01, n, 1), _exact(0.04, 0.01, n, 2), np.ones(n)
    (c,) = adjust([component("F", "c", (rg, b), (rp, b), margin=MARGIN, level=LEVEL)], ALPHA)
    assert c.adjusted["direction"] < ALPHA and c.adjusted["equivalence"] < ALPHA
    assert c.adjusted["weakening"] < ALPHA  # and weaker than the grid by more than the margin
    assert c.verdict == "vanishes"  # equivalence is asked first


def test_decide_order_of_the_second_version():
    assert decide(0.3, True, False, False, True) == "holds"
    assert decide(0.3, True, False, False, False) == "holds in direction"
    assert decide(0.3, True, False, True, False) == "weakens"
    assert decide(0.05, True, True, False, True) == "vanishes"
    assert decide(-0.3, True, False, False, True) == "reverses"


def test_the_rank_test_is_reported_and_flagged_where_it_differs():
    # F4-like skew: 19 seeds a little in the paper's direction, one far against it
    n = 20
    rp = np.r_[np.full(n - 1, 0.1) + _exact(0.0, 0.01, n - 1), -8.4]
    b = np.ones(n)
    c = component("F4", "robots=2", (rp, b), (rp, b), margin=MARGIN, level=LEVEL)
    (c,) = adjust([c], ALPHA)
    assert c.adjusted["direction"] > ALPHA  # the t test sees no direction (one seed drags)
    assert c.adjusted["rank_direction"] < ALPHA  # the signed-rank test does
    assert c.rank_disagrees == "direction, grid_direction"
    assert c.verdict == "inconclusive"  # the verdict stays the t test's
    md = components_markdown([c], "T")
    assert "differs: direction, grid_direction" in md
    row = {k: "" if isinstance(v, float) and math.isnan(v) else str(v) for k, v in c.row().items()}
    assert from_row(row).rank_disagrees == c.rank_disagrees
    (agree,) = adjust([_comp(0.3, 0.3, n=20)], ALPHA)
    assert agree.rank_disagrees == "" and "| agrees |" in components_markdown([agree], "T")


def test_post_hoc_verdicts_are_labelled_on_every_row():
    comps = adjust([_comp(0.3, 0.3), _comp(0.3, 0.3, name="robots=4", seed=5)], ALPHA)
    md = components_markdown(comps, "T", post_hoc=True)
    assert md.count("(post hoc)") == 2
    assert "(post hoc)" not in components_markdown(comps, "T")


def test_a_component_read_back_from_its_csv_row_is_the_component():
    """Every number of the row comes back (NaN from an empty cell or a column an older folder
    lacks), p-values from the Holm-adjusted columns, the sides field by field."""
    (c,) = adjust([_comp(0.5, 0.45, n=6)], ALPHA)
    row = {k: "" if isinstance(v, float) and math.isnan(v) else str(v) for k, v in c.row().items()}
    back = from_row(row)
    for name in ("grid", "physics"):
        a, b = dataclasses.astuple(getattr(back, name)), dataclasses.astuple(getattr(c, name))
        assert a == pytest.approx(b, abs=1e-4)  # the CSV keeps four decimals
    assert back.margin == c.margin
    assert (back.difference, back.diff_low, back.diff_high) == pytest.approx(
        (c.difference, c.diff_low, c.diff_high), abs=1e-4
    )
    assert back.adjusted == pytest.approx(c.adjusted, abs=1e-6) and back.adjusted  # Holm p's
    assert (back.finding, back.component, back.labels) == (c.finding, c.component, c.labels)
    assert (back.n, back.runs_used, back.runs_design) == (c.n, c.runs_used, c.runs_design)
    assert (back.verdict, back.grid_verdict) == (c.verdict, c.grid_verdict)
    assert back.p_direction == pytest.approx(c.adjusted["direction"], abs=1e-4)  # the Holm p
    assert back.p_rank_direction == pytest.approx(c.adjusted["rank_direction"], abs=1e-4)
    row["margin"] = ""  # an empty cell
    del row["rel_diff_low"]  # columns an older folder's CSV lacks
    del row["p_rank_direction_holm"], row["rank_disagrees"]
    back = from_row(row)
    assert math.isnan(back.margin) and math.isnan(back.diff_low)
    assert math.isnan(back.p_rank_direction) and back.rank_disagrees == ""


def test_a_mixed_verdict_names_its_components_and_joins_a_run_of_robot_counts():
    from marsbullet.report.verdicts import _summary

    assert _summary([("robots=2", "holds"), ("robots=3", "holds")]) == "holds"
    run = [("robots=2", "holds"), ("robots=3", "holds"), ("robots=4", "holds"),
           ("robots=1", "inconclusive")]  # fmt: skip
    assert _summary(run) == "mixed: holds (robots 2-4), inconclusive (robots 1)"
    two = [("robots=2", "holds"), ("robots=3", "holds"), ("robots=5", "weakens")]
    assert _summary(two) == "mixed: holds (robots 2, 3), weakens (robots 5)"  # two: listed
    gap = [("robots=1", "holds"), ("robots=2", "holds"), ("robots=4", "holds"),
           ("robots=3", "vanishes")]  # fmt: skip
    assert _summary(gap) == "mixed: holds (robots 1, 2, 4), vanishes (robots 3)"
    names = [("map=flat", "holds"), ("map=rugged", "holds"), ("map=x", "holds"),
             ("map=y", "reverses")]  # fmt: skip
    assert _summary(names) == "mixed: holds (map flat, rugged, x), reverses (map y)"


def test_a_component_says_which_sides_do_not_pair_and_keeps_its_defaults():
    with pytest.raises(ValueError, match="F robots=3: the sides must pair seed by seed"):
        component("F", "robots=3", ([1.0, 2.0], [1.0, 1.0]), ([1.0], [1.0]), margin=0.1,
                  level=0.95)  # fmt: skip
    c = component("F", "all", ([1.0, 2.0], [1.0, 1.0]), ([1.0, 2.0], [1.0, 1.0]), margin=0.1,
                  level=0.95)  # fmt: skip
    assert (c.runs_used, c.runs_design, c.left_out) == (0, 0, "")


def test_a_component_tests_both_sides_and_the_rank_noninferiority_of_the_difference():
    from marsbullet.report import inference

    c = _comp(0.5, 0.3, n=8, sd=0.05)
    rg = np.asarray([x for x in _comp_ratios(0.5, 0.3, n=8, sd=0.05)[0]])
    rp = np.asarray([x for x in _comp_ratios(0.5, 0.3, n=8, sd=0.05)[1]])
    assert c.p_grid_equivalence == pytest.approx(inference.p_equivalent(rg, MARGIN))
    assert c.p_rank_noninferiority == pytest.approx(inference.w_above(rp - rg, -MARGIN))


def _comp_ratios(grid_rel, phys_rel, n=10, sd=0.02, seed=1):
    """The relative effects per seed that :func:`_comp` builds its component from."""
    rng = np.random.default_rng(seed)
    shared = sd * rng.standard_normal(n)
    g = grid_rel + shared + sd * rng.standard_normal(n)
    p = phys_rel + shared + sd * rng.standard_normal(n)
    return g, p


def test_the_grid_side_vanishes_when_its_equivalence_is_significant():
    (c,) = adjust([_comp(0.0, 0.5, n=12, sd=0.005)], ALPHA)
    assert c.grid_verdict == "vanishes"


def test_a_finding_with_mixed_signs_on_one_side_gets_no_aggregate_effect():
    a, b = _verdict(0.5, 0.5, name="robots=2"), _verdict(-0.5, 0.5, name="robots=3")
    (row,) = finding_rows([a, b], {})
    assert row["grid_effect"] is None or (
        isinstance(row["grid_effect"], float) and math.isnan(row["grid_effect"])
    )


def test_left_out_runs_of_two_components_are_joined_in_the_finding_row():
    a = component("F", "robots=2", ([1.0, 2.0], [1.0, 1.0]), ([1.0, 2.0], [1.0, 1.0]),
                  margin=0.1, level=0.95, left_out="seed 3 stalled")  # fmt: skip
    b = component("F", "robots=3", ([1.0, 2.0], [1.0, 1.0]), ([1.0, 2.0], [1.0, 1.0]),
                  margin=0.1, level=0.95, left_out="seed 4 stalled")  # fmt: skip
    (row,) = finding_rows(adjust([a, b], ALPHA), {})
    assert row["left_out"] == "robots=2: seed 3 stalled; robots=3: seed 4 stalled"


def test_numbers_in_the_tables_round_and_print_at_their_boundaries():
    from marsbullet.report.verdicts import _ci, _fmt, _round, rank_cell

    assert _fmt(1000.0) == "1,000" and _fmt(999.0) == "999" and _fmt(math.nan) == "–"
    assert _ci(1.0, math.nan) == "" and _ci(math.nan, 1.0) == "" and _ci(1.0, 2.0) == "[1, 2]"
    assert math.isnan(_round(None)) and math.isnan(_round(math.inf)) and _round(0.123456) == 0.1235
    old = _verdict(0.5, 0.5)
    old.adjusted.clear()  # a row written before the rank test was part of the plan
    assert rank_cell(old) == "–"


def test_holds_needs_non_inferiority_shown_unless_the_caller_gives_it():
    assert decide(0.5, True, False, weaker=False) == "holds in direction"  # default: not shown
    assert decide(0.5, True, False, weaker=False, noninferior=True) == "holds"
