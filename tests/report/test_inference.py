"""The small-sample inference of the validation study covers: nominal 95 % t intervals on
synthetic paired data, normal and heavy-tailed, cover 93-97 % at n = 5, 10 and 20."""

import math

import numpy as np
import pytest

from marsbullet.report import inference


@pytest.mark.parametrize("draw", ["normal", "t3"])
@pytest.mark.parametrize("n", [5, 10, 20])
def test_t_intervals_cover_at_small_n(draw, n):
    # 20,000 synthetic studies: the standard error of a coverage near 0.95 is 0.0015, so the
    # 93-97 % band is 13 standard errors wide on either side
    side, diff = inference.coverage(np.random.default_rng(1000 + n), draw, n, reps=20_000)
    assert 0.93 <= side <= 0.97 and 0.93 <= diff <= 0.97, (draw, n, side, diff)


@pytest.mark.slow
@pytest.mark.parametrize("draw", ["normal", "t3"])
@pytest.mark.parametrize("n", [5, 10, 20])
def test_t_intervals_cover_at_small_n_precisely(draw, n):
    side, diff = inference.coverage(np.random.default_rng(2000 + n), draw, n, reps=400_000)
    assert 0.94 <= side <= 0.97 and 0.94 <= diff <= 0.97, (draw, n, side, diff)


def test_skewed_effects_are_the_known_weak_spot():
    # documented, not a target: a lognormal effect covers well below 95 % at n = 5
    side, _ = inference.coverage(np.random.default_rng(7), "lognormal", 5, reps=20_000)
    assert side < 0.9


def test_holm_matches_its_definition():
    p = [0.01, 0.04, 0.03, 0.005]
    # sorted 0.005, 0.01, 0.03, 0.04 -> x4, x3, x2, x1, then running maxima
    assert inference.holm(p) == pytest.approx([0.03, 0.06, 0.06, 0.02])
    assert inference.holm([]) == []


def test_tost_and_one_sided_tests():
    x = np.array([0.01, -0.02, 0.015, 0.0, 0.005, -0.01])
    assert inference.p_equivalent(x, 0.1) < 0.001  # well inside +-0.1
    assert inference.p_equivalent(x + 0.2, 0.1) > 0.5
    assert inference.p_below(x - 0.5, -0.1) < 0.001 and inference.p_above(x, 0.0) > 0.05
    assert inference.p_two_sided([1.0]) == 1.0  # one value: no test
    assert inference.p_two_sided([2.0, 2.0, 2.0]) == 0.0  # no spread, not 0


def test_clopper_pearson_and_kaplan_meier():
    lo, hi = inference.clopper_pearson(5, 5, 0.95)
    assert hi == 1.0 and lo == pytest.approx(0.025 ** (1 / 5))  # (alpha/2)^(1/n)
    assert inference.clopper_pearson(0, 5, 0.95)[0] == 0.0
    lo, hi = inference.clopper_pearson(2, 5, 0.95)
    assert lo == pytest.approx(0.0527, abs=1e-3) and hi == pytest.approx(0.8534, abs=1e-3)
    # the lone base rover: 3 runs stalled early (censored), 2 finished late
    t, done = [831, 1211, 2792, 7091, 7128], [False, False, False, True, True]
    assert inference.km_median(t, done) == 7091.0
    assert inference.restricted_mean(t, done, 5819) == 5819.0  # none finished by tau
    assert inference.restricted_mean([10, 20], [True, True], 30) == pytest.approx(15.0)
    # one of three finished, the others censored later: S stays at 2/3, no median
    assert math.isnan(inference.km_median([5, 6, 7], [True, False, False]))


def test_one_sided_p_of_a_sample_with_no_spread_is_the_limit():
    # se = 0: the t statistic is +-infinity (or 0/0 at the bound), p its limit
    assert inference.p_below([1.0, 1.0, 1.0], 2.0) == 0.0  # mean surely below 2
    assert inference.p_below([3.0, 3.0, 3.0], 2.0) == 1.0
    assert inference.p_below([2.0, 2.0, 2.0], 2.0) == 0.5  # on the bound: half
    assert inference.p_above([3.0, 3.0, 3.0], 2.0) == 0.0
    assert inference.p_above([2.0, 2.0, 2.0], 2.0) == 0.5


def test_a_proportion_of_one_run_has_an_interval_and_of_none_not():
    assert all(math.isnan(v) for v in inference.clopper_pearson(0, 0, 0.95))
    lo, hi = inference.clopper_pearson(1, 1, 0.95)
    assert lo == pytest.approx(0.025) and hi == 1.0  # (alpha/2)^(1/1)


def test_kaplan_meier_takes_finished_flags_as_integers():
    # 0/1 flags (a CSV's) must mask, not index: the same curve as bools
    t, done = [10, 20, 30], [1, 0, 1]
    a, s = inference.kaplan_meier(t, done)
    b, r = inference.kaplan_meier(t, [True, False, True])
    assert a.tolist() == b.tolist() == [0.0, 10.0, 30.0] and s.tolist() == r.tolist()
    assert s.tolist() == pytest.approx([1.0, 2 / 3, 0.0])


def test_the_synthetic_noises_are_centred_with_their_spread():
    rng = np.random.default_rng(3)
    for draw in ("normal", "t3", "lognormal"):
        x = inference._noise(rng, draw, (200_000,))
        assert (
            x.shape == (200_000,) and abs(float(np.median(x) if draw == "t3" else x.mean())) < 0.02
        )
    # E|T| of Student t with 3 degrees of freedom is 2 sqrt(3) / pi (with 4: exactly 1)
    t3 = inference._noise(rng, "t3", (400_000,))
    assert float(np.abs(t3).mean()) == pytest.approx(2 * math.sqrt(3) / math.pi, abs=0.01)
    with pytest.raises(ValueError, match="unknown draw 'cauchy'"):
        inference._noise(rng, "cauchy", (3,))


def test_coverage_at_three_seeds_uses_the_sample_standard_deviation():
    # n = 3: with ddof 0 the interval is sqrt(2/3) as wide and covers ~0.88, not 0.95
    side, diff = inference.coverage(np.random.default_rng(11), "normal", 3, reps=40_000)
    assert 0.94 <= side <= 0.96 and 0.94 <= diff <= 0.96


def test_two_values_are_a_test_and_one_is_none():
    from scipy import stats

    x = [0.4, 0.9]  # two values: every test runs (one value: p 1, no interval)
    assert inference.p_two_sided(x) == pytest.approx(stats.ttest_1samp(x, 0.0).pvalue)
    assert inference.p_two_sided(x, mu0=0.65) == pytest.approx(1.0)  # mu0 is the mean
    assert inference.p_two_sided(x, mu0=0.3) == pytest.approx(stats.ttest_1samp(x, 0.3).pvalue)
    below = stats.ttest_1samp(x, 1.0, alternative="less").pvalue
    assert inference.p_below(x, 1.0) == pytest.approx(below)  # df n - 1, exactly scipy's
    assert inference.p_above(x, 0.0) == pytest.approx(
        stats.ttest_1samp(x, 0.0, alternative="greater").pvalue
    )
    assert math.isfinite(inference.t_interval(x, 0.95)[1])
    assert inference.p_below([0.4], 1.0) == 1.0 and inference.p_above([0.4], 0.0) == 1.0
    assert math.isnan(inference.t_interval([0.4], 0.95)[1])
    assert inference.p_two_sided([2.0, 2.0, 2.0], mu0=2.0) == 1.0  # no spread, on mu0
    assert inference.w_two_sided([0.3, 0.5]) == pytest.approx(stats.wilcoxon([0.3, 0.5]).pvalue)
    assert inference.w_two_sided([0.3]) == 1.0


def test_signed_rank_tests_drop_zeros_and_shift_by_their_centre():
    from scipy import stats

    x = [0.0, 0.0, 1.0, 2.0, 3.5, -0.5, 1.0]
    kept = [1.0, 2.0, 3.5, -0.5, 1.0]  # the zero differences dropped, ones kept
    assert inference.w_two_sided(x) == pytest.approx(stats.wilcoxon(kept).pvalue)
    shifted = [v - 0.25 for v in x]
    assert inference.w_two_sided(x, mu0=0.25) == pytest.approx(stats.wilcoxon(shifted).pvalue)
    greater = stats.wilcoxon(kept, alternative="greater").pvalue
    assert inference.w_above(x, 0.0) == pytest.approx(greater)
    assert inference.w_above(x, 0.0) < inference.w_two_sided(x)  # one-sided, not two
