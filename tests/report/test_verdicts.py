"""The paired verdict rule on synthetic paired data."""

import numpy as np
import pytest

from marsbullet.report.verdicts import decide, paired_verdict, verdicts_markdown


def _data(physics_mean, physics_sd=0.1, n=10, seed=1):
    rng = np.random.default_rng(seed)
    grid = 1.0 + 0.1 * rng.standard_normal(n)
    return grid, physics_mean + physics_sd * rng.standard_normal(n)


def test_a_known_effect_on_both_bodies_holds():
    grid, phys = _data(0.95)
    assert paired_verdict("F", grid, phys).verdict == "holds"


def test_a_sign_flip_reverses():
    grid, phys = _data(-1.0)
    v = paired_verdict("F", grid, phys)
    assert v.verdict == "reverses" and v.physics_effect < 0 < v.grid_effect


def test_noise_is_inconclusive():
    grid, phys = _data(0.0, physics_sd=2.0)
    assert paired_verdict("F", grid, phys).verdict == "inconclusive"


def test_a_much_smaller_effect_of_the_same_sign_weakens():
    grid, phys = _data(0.3, physics_sd=0.05)
    assert paired_verdict("F", grid, phys).verdict == "weakens"


def test_min_over_components_needs_every_component():
    rng = np.random.default_rng(0)
    grid = 1.0 + 0.1 * rng.standard_normal((10, 3))
    phys = grid.copy()
    phys[:, 2] = -1.0 + 0.1 * rng.standard_normal(10)  # one robot count flips
    assert paired_verdict("F", grid, phys, how="mean").verdict == "weakens"
    assert paired_verdict("F", grid, phys, how="min").verdict == "reverses"


def test_decide_edges_and_table():
    assert decide(1.0, (-0.5, 2.0), 0.0, (-1.5, 1.0), (0.5, 1.5)) == "inconclusive"
    assert decide(1.0, (1.5, 2.0), 0.7, (0.1, 1.0), (0.5, 1.5)) == "holds"  # stronger on physics
    assert decide(-1.0, (-2.0, -1.5), -0.7, (-1.0, -0.1), (-1.5, -0.5)) == "holds"  # both opposite
    with pytest.raises(ValueError):
        paired_verdict("F", [1.0], [1.0])
    md = verdicts_markdown([paired_verdict("F1", *_data(0.95))])
    assert "| F1 |" in md and "holds" in md


@pytest.mark.parametrize("grid_mean", [-0.05, 0.0, 0.05])
def test_a_grid_effect_it_cannot_tell_from_zero_takes_the_papers_direction(grid_mean):
    # the reference shows nothing (its sign is noise); physics shows the opposite of the paper
    # clearly: "reverses" whatever the sign of the reference's noise
    rng = np.random.default_rng(5)
    grid = grid_mean + rng.normal(0.0, 1.0, 12)
    grid -= grid.mean() - grid_mean  # exactly that mean: its interval spans 0
    phys = -3.0 + rng.normal(0.0, 0.2, 12)
    v = paired_verdict("T", grid, phys)
    assert v.grid_ci_low < 0 < v.grid_ci_high and v.verdict == "reverses"
    assert paired_verdict("T", grid, -phys).verdict == "holds"  # the paper's direction


def test_grid_alone_says_what_the_grid_shows_by_its_own_interval():
    from marsbullet.report.verdicts import grid_alone

    rng = np.random.default_rng(3)
    shows = paired_verdict("A", rng.normal(1.0, 0.1, 20), rng.normal(1.0, 0.1, 20))
    opposite = paired_verdict("B", rng.normal(-1.0, 0.1, 20), rng.normal(-1.0, 0.1, 20))
    noise = paired_verdict("C", rng.normal(0.0, 1.0, 20), rng.normal(1.0, 0.1, 20))
    assert grid_alone(shows) == "the paper's finding"
    assert opposite.verdict == "holds" and grid_alone(opposite) == "the opposite"
    assert grid_alone(noise) == "not significant"


def test_a_value_missing_on_one_body_leaves_the_pair_out_on_both():
    # seed 2's physics run did not finish (no finish time): its grid value must not count
    grid = np.array([[1.0, 2.0], [1.2, 2.2], [100.0, 2.1]])
    phys = np.array([[0.9, 1.9], [1.1, 2.1], [np.nan, 2.0]])
    v = paired_verdict("F3", grid, phys)
    assert v.grid_effect == pytest.approx(np.mean([1.1, 2.1]))
    assert v.physics_effect == pytest.approx(np.mean([1.0, 2.0]))
