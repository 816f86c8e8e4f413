"""The figures a run's record takes from the brain (losses, cells left out, moves per cell),
meetings closed only by their own pair, a completed exchange's reset, and the planner's routes
on weighted maps."""

from __future__ import annotations

import numpy as np

from marsbullet.brain.exploration.mission import ExplorationBrain, ExplorationConfig, Mode
from marsbullet.brain.exploration.recorder import metrics, moves_metrics
from marsbullet.brain.planner import Planner
from tests.brain.test_brain_reports import START, W, cell, make


def test_loss_figures_before_any_loss_and_after_one():
    b = make(n=2, know=False)
    assert b.loss_stats() == {
        "lost_robots": [], "lost_unique_data": 0, "cells_lost": 0,
        "extra_moves_after_loss": 0, "stranded_robots": [],
    }  # fmt: skip
    b.sense(0, np.array([cell(1, 1), cell(2, 1)]))
    b.robots[0].moves = 3
    b.lost(0)
    b.robots[1].moves = 5
    assert b.loss_stats() == {
        "lost_robots": [0], "lost_unique_data": 2, "cells_lost": 2,
        "extra_moves_after_loss": 5, "stranded_robots": [],
    }  # fmt: skip


def test_cells_left_out_of_completion_by_why():
    keep_out = np.zeros((W, W), dtype=bool)
    keep_out[:, 4] = True  # a column the traversability map forbids: the right part is cut off
    cfg = ExplorationConfig(strategy="base")
    rngs = [np.random.default_rng(k) for k in range(1)]
    b = ExplorationBrain(
        np.ones((W, W), dtype=bool), np.ones(W * W), 1, START, cfg,
        np.ones(W * W, dtype=np.int64), rngs, kernels="numpy", keep_out=keep_out,
    )  # fmt: skip
    got = b.unreachable_cells()
    assert got == {"blocked_after_retries": 0, "behind_blocked": 0, "keep_out": W,
                   "behind_keep_out": 3 * W}  # fmt: skip
    assert metrics(b, 0)["unreachable_cells"] == 4 * W
    assert make().unreachable_cells() == {"blocked_after_retries": 0, "behind_blocked": 0}


def test_moves_per_cell_for_robots_that_know_one_cell():
    b = make(n=2, know=False)
    b.sense(0, np.array([cell(0, 0)]))
    b.sense(1, np.array([cell(0, 0)]))  # one cell seen by the team, one known to each
    got = moves_metrics(b, [3.0, 5.0])
    assert got == {"moves": 8.0, "moves_per_cell_total": 8.0, "moves_per_cell_per_robot": 4.0}
    record = metrics(b, 7)
    assert record["stalled"] is False and record["steps"] == 7


# ---------------------------------------------------------------------- meetings
def test_a_meeting_is_closed_only_by_its_own_pair():
    b = make(n=3, strategy="rendezvous")
    r0, r1, r2 = b.robots
    m = b.meetings.agree(r0, r1, (cell(3, 3), cell(3, 3)), ([START], [START]), 50)
    b.meetings.met(r0, r2)  # robot 0 met another robot: its meeting with 1 stays open
    b.meetings.met(r0, None)  # ... or the base
    b.meetings.cut_short(r2, r0)  # robot 2 has no meeting
    assert b.meetings.open() == [m] and m.end == ""
    b.meetings.met(r1, r0)
    assert m.end == "met" and b.meetings.open() == []
    assert b.meetings._open == {}  # neither partner's entry left behind


def test_a_completed_exchange_leaves_both_free_and_their_maps_apart():
    b = make(strategy="rendezvous", know=False)
    r, p = b.robots
    b.sense(0, np.array([cell(1, 1)]))
    for robot in (r, p):
        robot.mode, robot.partner, robot.meeting_cell = Mode.TO_MEETING, 1 - robot.rid, 9
        robot.base_wait_until = 4
    b.transfers.exchange(r, p)
    for robot in (r, p):
        assert robot.mode is Mode.EXPLORE and robot.partner is None
        assert robot.meeting_cell == -1 and robot.base_wait_until == -1
    assert p.knowledge.safe[cell(1, 1)]
    r.knowledge.safe[cell(6, 6)] = True  # what one learns later is its own
    assert not p.knowledge.safe[cell(6, 6)]


# ---------------------------------------------------------------------- the planner
def test_routes_refuse_an_unsafe_start_and_enter_an_unsafe_goal_on_weighted_maps():
    costs = np.ones(W * W)
    costs[cell(3, 0)] = 5.0  # a weighted map: A* plans it
    p = Planner((W, W), costs, "numpy")
    safe = np.ones(W * W, dtype=bool)
    safe[cell(0, 0)] = False
    assert p.route(cell(0, 0), cell(5, 0), safe) is None  # an unsafe start
    safe[cell(0, 0)] = True
    safe[cell(6, 0)] = False  # the goal itself unknown: the last step enters it
    route = p.route_into(cell(0, 0), cell(6, 0), safe)
    assert route[0] == cell(0, 0) and route[-1] == cell(6, 0)
    assert cell(3, 0) not in route and len(route) == 7  # round the dear cell, no longer
    assert all(safe[c] for c in route[:-1])
