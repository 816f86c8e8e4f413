"""The figures a run's record takes from the brain (losses, cells left out, moves per cell),
meetings closed only by their own pair, a completed exchange's reset, and the planner's routes
on weighted maps."""

from __future__ import annotations

from collections import deque

import numpy as np
import pytest

from marsbullet.brain.exploration.mission import ExplorationBrain, ExplorationConfig, Mode
from marsbullet.brain.exploration.recorder import metrics, moves_metrics
from marsbullet.brain.planner import Planner
from tests.brain.test_brain_orders import Links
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
    b.meetings.met(r0, r1)  # closed from robot 0's side: its entry was kept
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


def test_unit_cost_routes_refuse_an_unsafe_start_and_weighted_ones_keep_to_safe_cells():
    p = Planner((W, W), np.ones(W * W), "numpy")
    safe = np.ones(W * W, dtype=bool)
    safe[cell(0, 0)] = False
    assert p.route(cell(0, 0), cell(5, 0), safe) is None
    assert p.route(cell(5, 0), cell(0, 0), safe) is None
    costs = np.ones(W * W)
    costs[cell(3, 0)] = 9.0
    weighted = Planner((W, W), costs, "numpy")
    safe = np.ones(W * W, dtype=bool)
    safe[[cell(x, y) for x in (2, 3, 4) for y in (1, 2)]] = False  # a block the route must round
    safe[cell(6, 0)] = False
    route = weighted.route_into(cell(0, 0), cell(6, 0), safe)
    assert route[-1] == cell(6, 0) and all(safe[c] for c in route[:-1])


def test_the_uniform_policy_plans_to_the_last_frontier_cell():
    from marsbullet.brain.exploration.frontier import plan_to_frontier

    p = Planner((W, W), np.ones(W * W), "numpy")
    known = np.ones(W * W, dtype=bool)
    known[cell(7, 7)] = False  # one frontier cell left
    safe = known.copy()
    plan = plan_to_frontier(p, START, known, safe, "uniform", np.random.default_rng(0))
    assert plan is not None and plan[-1] == cell(7, 7) and len(plan) == 7


def test_cells_behind_a_keep_out_column_count_apart_and_completion_ignores_them():
    keep_out = np.zeros((W, W), dtype=bool)
    keep_out[:, 5] = True  # columns 6 and 7 cut off
    b = ExplorationBrain(
        np.ones((W, W), dtype=bool), np.ones(W * W), 1, START, ExplorationConfig(strategy="base"),
        np.ones(W * W, dtype=np.int64), [np.random.default_rng(0)], kernels="numpy",
        keep_out=keep_out,
    )  # fmt: skip
    assert b.unreachable_cells()["behind_keep_out"] == 2 * W
    assert not b.done
    b.sense(0, np.flatnonzero(~keep_out.reshape(-1) & (np.arange(W * W) % W < 5)))
    assert b.done  # every cell it can reach is seen


def test_a_next_step_seen_impassable_drops_the_plan_under_either_replan_rule():
    passable = np.ones((W, W), dtype=bool)
    passable[0, 3] = False
    cfg = ExplorationConfig(strategy="none", replan="trip")
    b = ExplorationBrain(
        passable, np.ones(W * W), 1, START, cfg, np.ones(W * W, dtype=np.int64),
        [np.random.default_rng(0)], kernels="numpy",
    )  # fmt: skip
    r = b.robots[0]
    r.path, r.target = deque([cell(2, 0), cell(3, 0)]), cell(5, 5)
    b.entered(0, cell(1, 0), np.array([cell(2, 0)]))
    assert list(r.path) == [cell(2, 0), cell(3, 0)]  # nothing new about the next step
    b.entered(0, cell(2, 0), np.array([cell(3, 0)]))  # the next cell is seen impassable
    assert not r.path and r.transfer_moves == 0 and r.moves == 2
    r.mode = Mode.TO_BASE
    none = np.array([], dtype=np.int64)
    b.entered(0, cell(1, 0), none)
    b.entered(0, cell(0, 0), none)
    assert r.transfer_moves == 2


def test_cooldowns_run_out_at_their_tick_for_every_robot():
    b = make(n=3)
    b.robots[1].avoid = np.zeros(W * W, dtype=bool)
    b.robots[1].avoid[9] = True
    b.robots[1].avoid_until[9] = 12
    b._retry_blocked(11)
    assert b.robots[1].avoid[9]
    b._retry_blocked(12)  # robot 0 (nothing left out) first, then robot 1
    assert not b.robots[1].avoid[9] and 9 not in b.robots[1].avoid_until


def test_cells_found_add_up_and_units_are_ints_while_whole():
    from marsbullet.brain.exploration.knowledge import DataLedger, units

    b = make(know=False)
    b.sense(0, np.array([1, 2]))
    b.sense(0, np.array([2, 3, 4]))
    assert b.robots[0].cells_found == 4 and b.counters_of(0) == (0, 4, 0)
    assert units(3.0) == 3 and type(units(3.0)) is int
    assert units(1 / 3) == 0.333333 and units(2 / 3) == 0.666667
    DataLedger(np.ones(4), 15, "numpy")
    for n in (0, 16):
        with pytest.raises(ValueError, match=r"^the ledger supports 1\.\.15 robots$"):
            DataLedger(np.ones(4), n, "numpy")


def test_a_run_with_every_robot_lost_is_recorded_stalled_and_its_transfer_share():
    b = make(n=1, know=False)
    b.sense(0, np.array([1]))
    r = b.robots[0]
    r.moves, r.transfer_moves = 1, 1
    assert metrics(b, 3)["transfer_share"] == 1.0
    b.lost(0)
    rec = metrics(b, 4)
    assert rec["stalled"] is True and rec["completed"] is False


def test_unknown_strategies_and_bad_options_are_named():
    from marsbullet.brain.exploration.strategies import get_strategy, options_of

    with pytest.raises(KeyError, match="unknown strategy 'nope' \\(known: base, rendezvous, none"):
        get_strategy("nope")
    with pytest.raises(ValueError, match=r"^relays: Input should be greater than or equal to 1$"):
        options_of("relay", {"relays": 0})
    with pytest.raises(ValueError, match=r"^bogus: Extra inputs are not permitted$"):
        options_of("relay", {"bogus": 1})


def test_a_range_only_link_meeting_reaches_exactly_the_meeting_range():
    b = make(strategy="rendezvous", meeting="link", meeting_range=2.0)
    s = b.strategy
    assert s._in_range(cell(1, 1), cell(3, 1))  # 2 cells: in range
    assert not s._in_range(cell(1, 1), cell(3, 2))  # 2.24 cells: out
    assert s._in_range(cell(1, 1), cell(2, 2))


def test_a_requester_three_cells_from_a_partner_that_cannot_move_stops_next_to_it():
    b = make(strategy="rendezvous", meeting_pair=True)
    p = b.robots[1]
    p.knowledge.safe[:] = False
    p.knowledge.safe[cell(3, 0)] = True  # the partner can stay where it is, nothing else
    b.strategy.request(b.robots[0], 5, Links({0: START, 1: cell(3, 0)}))
    r = b.robots[0]
    assert r.partner == 1 and list(r.path) == [cell(1, 0), cell(2, 0)] and not p.path
