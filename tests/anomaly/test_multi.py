"""Several devils: K chosen by BIC (static and passing), Hungarian matching to the truth."""

from __future__ import annotations

import numpy as np
import pytest

from marsbullet.brain.anomaly.multi import MultiSource
from marsbullet.brain.anomaly.passes import PassFitter
from marsbullet.brain.anomaly.readings import GradientMap, RobotReadings
from marsbullet.episode.devils import match_sources
from marsbullet.fields import DustDevil, FieldMill, make_field
from tests.anomaly.test_passes import SPREAD, passing, record


def roving_team(field, n=5, steps=100, seed=0, sigma=7.0, offset=30.0):
    """Robots on random walks over a 100 m map reading through noisy, offset mills."""
    rng = np.random.default_rng(seed)
    team = []
    for _ in range(n):
        mill = FieldMill(sigma, float(rng.uniform(-offset, offset)))
        robot = RobotReadings(grads=GradientMap())
        cell = rng.integers(10, 90, 2)
        for k in range(steps + 1):
            x, y = cell + 0.5
            v = mill.measure_one(float(field.value(np.array([x, y, 0.0]), 0.0)), rng)
            robot.observe(x, y, 5.0 * k, v, k - 1)
            cell = np.clip(cell + rng.integers(-1, 2, 2) * rng.integers(1, 4), 0, 99)
        team.append(robot)
    return team


@pytest.mark.parametrize("devils", [[(25.0, 70.0)], [(25.0, 70.0), (75.0, 30.0)]])
def test_static_sources_k_by_bic(devils):
    field = make_field("physical", [DustDevil(x, y, 5000.0) for x, y in devils])
    team = roving_team(field)
    est = MultiSource(model="image_charge", sigma=7.0)
    pred = est.predict(team[0], team[1:], share=True)
    found = pred.info["sources"]
    assert pred.info["k"] == len(devils)
    m = match_sources([[s["x"], s["y"]] for s in found], devils, gate=10.0)
    assert not m.misses and not m.false
    assert max(d for _, _, d in m.pairs) < 2.0
    assert all(abs(s["strength"] / 5000.0 - 1) < 0.1 for s in found)


def test_two_devils_passing_at_once_are_two_tracks():
    (d1, p1), (d2, _p2) = passing(5.0, 10.0, 30.0, 60.0), passing(6.0, -20.0, -35.0, 66.0)
    field = make_field("physical", [d1, d2])
    series = record(field, SPREAD, [np.arange(0.0, 130.0, 0.1)] * 5, seed=5)
    sel = PassFitter(k_max=3).fit(series)
    assert sel.best.k == 2, sel.bics
    found = [s.position(60.0) for s in sel.best.sources]
    m = match_sources(found, [p1, d2.position(60.0)], gate=10.0)
    assert not m.misses and not m.false and max(d for *_, d in m.pairs) < 2.0


def test_hungarian_matching_pairs_misses_and_false_detections():
    found = np.array([[0.0, 0.0], [10.0, 0.0], [500.0, 500.0]])
    true = np.array([[9.0, 0.5], [1.0, 0.0], [200.0, 0.0]])
    m = match_sources(found, true, gate=20.0)
    assert sorted((i, j) for i, j, _ in m.pairs) == [(0, 1), (1, 0)]
    assert m.misses == [2] and m.false == [2]
    # the assignment is global: the greedy nearest pair would take (1, 0) at 1.1 m and leave
    # found 0 with devil 1 at 1 m; here a single close pair must not block a better total
    m = match_sources([[0.0, 0.0], [2.0, 0.0]], [[1.9, 0.0], [5.0, 0.0]], gate=3.5)
    assert sorted((i, j) for i, j, _ in m.pairs) == [(0, 0), (1, 1)]
