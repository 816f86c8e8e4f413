"""The body hands the planner its cost map: the physics body its traversability, the grid the
run's hazard-level costs; keep-out cells are counted apart from completion."""

from __future__ import annotations

import math

import numpy as np
import pytest

from marsbullet.missions.exploration import Params, prepare

pytest.importorskip("pybullet")


def _brain(**kw):
    run = prepare(Params(map="random", size=(16, 16), robots=1, **kw), 0)
    with run.resources:
        return run.episode.brain, run.episode.body


def test_the_grid_plans_on_the_run_hazard_costs_and_keeps_nothing_out():
    brain, body = _brain(hazard_costs=(1.0, 2.0, 3.0, 4.0))
    assert body.cost_map() is None and brain.keep_out is None
    assert not brain.planner.unit  # the run's costs 1-4, not unit steps
    assert "keep_out" not in brain.unreachable_cells()


def test_the_physics_body_plans_on_its_traversability_map():
    brain, body = _brain(body="physics")
    costs, keep_out = body.cost_map()
    trav = body.world.traversability
    assert np.array_equal(keep_out, trav.keep_out.reshape(-1))
    assert np.all(np.isinf(costs[keep_out])) and np.all(np.isfinite(costs[~keep_out]))
    assert not brain.passable[keep_out].any()  # the brain never plans into keep-out
    # the run's own level costs replace the measured crossing times, keep-out stays
    _, body2 = _brain(body="physics", physics_hazard_costs=(1.0, 2.0, 3.0, 4.0))
    costs2, keep2 = body2.cost_map()
    assert np.array_equal(keep2, keep_out)
    level = trav.hazard.reshape(-1)
    ok = ~keep_out & (level == 2)
    if ok.any():
        slope = trav.cell_slope.reshape(-1)[ok]
        assert costs2[ok] == pytest.approx(2.0 / np.cos(slope))
    unreachable = brain.unreachable_cells()
    assert unreachable["keep_out"] == int((keep_out & brain.accessible).sum())
    assert math.isfinite(sum(unreachable.values()))
