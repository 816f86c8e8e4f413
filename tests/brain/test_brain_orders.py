"""A policy's orders carried out, cells a robot leaves out respected by every plan a strategy
makes, meetings aborted at their deadline, and the base's wait: the brain's smaller promises,
each on a small open map the robots know whole."""

from __future__ import annotations

from collections import deque

import numpy as np
import pytest

from marsbullet.brain.events import BASE, EventKind
from marsbullet.brain.exploration.mission import Mode
from marsbullet.brain.exploration.state import Order
from marsbullet.brain.planner import Planner
from tests.brain.test_brain_reports import START, Here, W, cell, events, make


class Links(Here):
    """Positions, and every link up (``short``: the short link too)."""

    def __init__(self, cells: dict[int, int], short: bool = False) -> None:
        super().__init__(cells)
        self.short = short

    def short_link(self, a, b):
        return self.short

    def long_link(self, a, b):
        return True

    def short_rate(self, a, b):
        return 1e9


def leave_out(r, cells) -> None:
    """Robot r leaves ``cells`` out of its plans for a while (after blocked reports)."""
    r.avoid = np.zeros(W * W, dtype=bool)
    for c in cells:
        r.avoid[c] = True
        r.avoid_until[c] = 1000


# ---------------------------------------------------------------------- orders
def test_a_goal_order_drives_to_that_cell_and_a_nearest_order_replaces_the_plan():
    b = make(goals="policy", know=False)
    r0, r1 = b.robots
    for r in b.robots:  # the top row known; what lies below is frontier
        r.knowledge.known[: 2 * W] = True
        r.knowledge.safe[: 2 * W] = True
    r1.path = deque([cell(7, 1)])
    leave_out(r0, [cell(3, 1)])
    b.order(0, Order.GOAL, cell(5, 2))
    b.order(1, Order.NEAREST)
    b.carry_out_orders(Links({0: cell(2, 1), 1: cell(6, 1)}))
    # over the top row round the left-out (3, 1) (no diagonal cuts its corners), then down
    assert list(r0.path) == [cell(2, 0), cell(3, 0), cell(4, 0), cell(5, 1), cell(5, 2)]
    assert r0.target == cell(5, 2)
    # the nearest frontier from (6, 1) is one move down: the old plan is gone
    assert len(r1.path) == 1 and r1.path[0] // W == 2 and abs(r1.path[0] % W - 6) <= 1


def test_an_order_to_an_unreachable_goal_leaves_the_robot_without_a_plan():
    b = make(goals="policy")
    r = b.robots[0]
    r.knowledge.safe[:] = False
    r.knowledge.safe[cell(2, 2)] = True
    b.order(0, Order.GOAL, cell(6, 6))
    b.carry_out_orders(Links({0: cell(2, 2), 1: START}))
    assert not r.path and r.no_plan


def test_an_own_order_plans_the_brains_trip_only_for_a_robot_without_one():
    def brain():
        b = make(goals="policy", know=False, frontier="uniform")
        for r in b.robots:
            r.knowledge.known[: 2 * W] = True
            r.knowledge.safe[: 2 * W] = True
        return b

    b, twin = brain(), brain()
    r0, r1 = b.robots
    r1.path = deque([cell(7, 1)])
    b.order(0, Order.OWN)
    b.order(1, Order.OWN)
    b.carry_out_orders(Links({0: cell(0, 1), 1: cell(6, 1)}))
    # the brain's own policy (uniform here, not the nearest frontier), from the same stream
    twin._plan_trip(twin.robots[0], cell(0, 1), "uniform")
    assert list(r0.path) == list(twin.robots[0].path)
    assert list(r1.path) == [cell(7, 1)]  # kept


def test_orders_to_a_robot_no_longer_exploring_are_dropped_and_the_next_carried_out():
    b = make(goals="policy")
    b.order(0, Order.BASE)
    b.order(1, Order.BASE)
    b.robots[0].mode = Mode.TO_MEETING  # it left exploring before the tick began
    b.carry_out_orders(Links({0: cell(5, 5), 1: cell(6, 6)}))
    assert b.robots[0].mode is Mode.TO_MEETING and not b.robots[0].path
    assert b.robots[1].mode is Mode.TO_BASE


def test_an_order_to_a_robot_that_is_not_exploring_is_refused_by_name():
    b = make(goals="policy")
    b.robots[1].mode = Mode.TO_BASE
    with pytest.raises(ValueError, match="robot 1 is in mode to_base, not exploring"):
        b.order(1, Order.BASE)


def test_a_robot_may_request_from_the_tick_before_its_retry_time():
    b = make()
    r = b.robots[0]
    r.retry_at = 10
    b._tick = 8
    assert not b.can_request(0)
    b._tick = 9
    assert b.can_request(0)  # the request goes out on tick 10
    r.mode = Mode.TO_BASE
    assert not b.can_request(0)


def test_frontier_targets_leave_out_the_cells_a_robot_avoids():
    b = make(know=False)
    r = b.robots[0]
    r.knowledge.known[: 2 * W] = True
    r.knowledge.safe[: 2 * W] = True
    leave_out(r, [cell(x, 2) for x in range(4)])
    got = b.frontier_targets(0, cell(1, 1), n=20, spread=0, reach=100)
    assert got.dtype.kind == "i"
    assert sorted(got[:, 0].tolist()) == [cell(x, 2) for x in range(4, W)]
    # standing in a left-out row, the robot still plans from its own cell: the frontier
    # cell below it (the diagonals would cut the corners of left-out cells)
    leave_out(r, [cell(x, 1) for x in range(W)])
    got = b.frontier_targets(0, cell(1, 1), n=20, spread=0, reach=100)
    assert got[:, 0].tolist() == [cell(1, 2)]


# ---------------------------------------------------------------------- left-out cells
WALL = [cell(4, y) for y in range(0, 6)]  # a wall of left-out cells with a gap below


def test_a_base_trip_goes_round_the_cells_a_robot_leaves_out():
    b = make(strategy="base")
    r = b.robots[0]
    leave_out(r, WALL)
    r.new_data = 10**6
    b.strategy.threshold(r, 5, Links({0: cell(7, 0), 1: START}))
    assert r.mode is Mode.TO_BASE and not set(r.path) & set(WALL)
    assert list(r.path)[-1] == START


def test_a_rendezvous_request_plans_round_the_cells_the_requester_leaves_out():
    b = make(strategy="rendezvous")
    r = b.robots[0]
    leave_out(r, WALL)
    links = Links({0: cell(7, 0), 1: cell(0, 0)})
    b.strategy.request(r, 5, links)
    assert r.mode is Mode.TO_MEETING and r.partner == 1
    assert not set(r.path) & set(WALL)


def test_a_rendezvous_meeting_lies_halfway_along_the_requesters_way_to_its_partner():
    b = make(strategy="rendezvous")
    links = Links({0: cell(0, 0), 1: cell(7, 7)})
    b.strategy.request(b.robots[0], 5, links)
    r, p = b.robots
    assert r.meeting_cell == p.meeting_cell == cell(4, 4)  # 4 moves each, on the diagonal
    assert list(r.path) == [cell(k, k) for k in range(1, 5)]
    ev = [e for e in b.drain_events() if e.kind is EventKind.MEETING_AGREED]
    assert [(e.robot, e.partner, e.cell, e.value) for e in ev] == [(0, 1, cell(4, 4), None)]


def test_a_long_way_offers_every_cell_up_to_the_candidates_limit():
    b = make(strategy="rendezvous")  # 32 candidates: a 7-move way offers all 8 cells
    links = Links({0: cell(0, 7), 1: cell(7, 0)})
    b.strategy.request(b.robots[0], 5, links)
    assert b.robots[0].meeting_cell == b.robots[1].meeting_cell
    x, y = b.robots[0].meeting_cell % W, b.robots[0].meeting_cell // W
    assert max(x, 7 - y) in (3, 4) and max(7 - x, y) in (3, 4)  # halfway, either side


def test_a_link_meetings_close_in_goes_round_the_cells_it_leaves_out():
    b = make(strategy="rendezvous", meeting="link")
    r = b.robots[0]
    for k, c in ((0, cell(0, 3)), (1, cell(7, 3))):
        robot = b.robots[k]
        robot.mode, robot.partner, robot.meeting_cell = Mode.TO_MEETING, 1 - k, c
        robot.meeting_deadline = 100
    leave_out(r, [cell(1, y) for y in range(1, 6)])
    b.strategy.travel(r, 10, Links({0: cell(0, 3), 1: cell(7, 3)}))
    assert r.path and not set(r.path) & set(r.avoid_until)


def test_a_relays_post_and_its_explorers_trip_avoid_the_cells_each_leaves_out():
    b = make(n=3, strategy="relay")
    relay, explorer = b.robots[2], b.robots[0]
    b.strategy.seen_at = {0: cell(7, 3)}
    leave_out(relay, [cell(x, y) for x in range(1, 4) for y in range(0, 3)])
    b.strategy._to_post(relay, START)
    assert relay.path and not set(relay.path) & set(relay.avoid_until)
    # the post is the middle of the relay's way round, not of the straight line
    plan = Planner((W, W), np.ones(W * W), "numpy")
    route = plan.route(START, cell(7, 3), b.safe(relay, START))
    assert relay.meeting_cell == route[int(0.5 * (len(route) - 1))]
    leave_out(explorer, [cell(x, 5) for x in range(2, W)])  # a row left out, open at the left
    b.strategy.threshold(explorer, 5, Links({0: cell(7, 7), 1: START, 2: relay.meeting_cell}))
    assert explorer.mode is Mode.TO_MEETING and explorer.partner == 2
    assert explorer.path and not set(explorer.path) & set(explorer.avoid_until)


# ---------------------------------------------------------------------- meetings and the base
def test_a_meeting_aborted_at_its_deadline_is_reported_and_both_may_ask_again_later():
    b = make(strategy="rendezvous")
    links = Links({0: cell(0, 0), 1: cell(7, 7)})
    for n in (1, 2):
        b.strategy.request(b.robots[0], 5, links)
        deadline = b.robots[0].meeting_deadline
        b.drain_events()
        b.begin_tick(deadline + 1)
        b.strategy.travel(b.robots[1], deadline + 1, links)
        aborted = events(b, EventKind.MEETING_ABORTED)
        assert [(e.robot, e.partner, e.cell) for e in aborted] == [(1, 0, cell(4, 4))]
        assert b.counters.aborted == n
        assert b.meetings.log[-1].end == "aborted"
        for r in b.robots:
            assert r.mode is Mode.EXPLORE and r.partner is None and not r.path
            assert r.retry_at == deadline + 1 + b.config.retry_interval


def test_a_lost_partner_is_not_sent_exploring_by_an_abort():
    b = make(strategy="rendezvous")
    links = Links({0: cell(0, 0), 1: cell(7, 7)})
    b.strategy.request(b.robots[0], 5, links)
    b.lost(0)
    deadline = b.robots[1].meeting_deadline
    b.strategy.travel(b.robots[1], deadline + 1, links)
    assert b.robots[0].mode is Mode.LOST and b.robots[1].mode is Mode.EXPLORE


def test_at_a_silent_base_a_robot_waits_then_explores_and_comes_back_later():
    b = make(strategy="base", base_wait=4, base_retry=9)
    r = b.robots[0]
    r.mode, r.path = Mode.TO_BASE, deque([cell(1, 0), START])
    silent = Links({0: cell(2, 0), 1: cell(5, 5)})
    b.strategy.travel(r, 3, silent)
    assert r.base_wait_until == -1  # still driving: no wait yet
    r.path.clear()
    b.strategy.travel(r, 6, silent)
    assert r.base_wait_until == 10 and r.mode is Mode.TO_BASE
    b.strategy.travel(r, 10, silent)
    assert r.mode is Mode.EXPLORE and r.retry_at == 19
    assert b.strategy.goal(r) is None


def test_a_base_trip_with_no_route_is_sought_again_at_once():
    b = make(strategy="base")
    r = b.robots[0]
    r.mode, r.retry_at = Mode.TO_BASE, 40
    b.strategy.no_route(r)
    assert r.mode is Mode.EXPLORE and r.retry_at == 0


def test_an_idle_relay_away_from_the_base_hearing_it_does_not_exchange_there():
    b = make(n=3, strategy="relay")
    relay = b.robots[2]
    relay.mode, relay.partner, relay.meeting_cell = Mode.TO_MEETING, None, cell(1, 0)
    b.base.known[cell(6, 6)] = True
    relay.knowledge.known[cell(6, 6)] = False
    b.strategy.travel(relay, 0, Links({0: cell(5, 5), 1: cell(6, 6), 2: cell(1, 0)}, short=True))
    assert not relay.knowledge.known[cell(6, 6)] and not b.transfers.timed
    assert b.counters.exchanges == 0


def test_an_explorer_next_to_the_post_with_robots_filling_cells_meets_from_where_it_is():
    b = make(n=3, strategy="relay", meeting_pair=True)
    relay, r = b.robots[2], b.robots[0]
    post = cell(5, 5)
    relay.mode, relay.partner, relay.meeting_cell = Mode.TO_MEETING, None, post
    b.strategy.threshold(r, 5, Links({0: cell(6, 6), 1: START, 2: post}))
    # two cells to the post: the explorer stops one short, next to it
    assert list(r.path) == [] and r.meeting_cell == cell(6, 6)


def test_the_data_a_base_sends_on_carries_the_bases_map_knowledge():
    from tests.radio.test_timed_exchange import START as T_START
    from tests.radio.test_timed_exchange import Links as TimedLinks
    from tests.radio.test_timed_exchange import brain

    b = brain({9: 2}, strategy="base")  # robot 0 alone holds cell 9
    links = TimedLinks(rate=100.0)
    links.cells[0] = links.cells[1] = T_START
    for k in (0, 1):
        b.robots[k].mode = Mode.TO_BASE
        b.begin_tick(k + 1)
        links.tick = k + 1
        b.communicate(k + 1, links)
        b.robots[1 - k].mode = Mode.EXPLORE
    r1 = b.robots[1]
    assert r1.knowledge.known[9] and r1.knowledge.safe[9]
    assert int(b.ledger.holders[9]) & int(b.ledger.bit(1))
    assert BASE not in (e.robot for e in b.drain_events())


def test_a_base_threshold_with_no_route_retries_later():
    b = make(strategy="base")
    r = b.robots[0]
    r.knowledge.safe[:] = False
    r.knowledge.safe[cell(5, 5)] = True
    b.strategy.threshold(r, 7, Links({0: cell(5, 5), 1: START}))
    assert r.mode is Mode.EXPLORE and r.retry_at == 7 + b.config.retry_interval


@pytest.mark.parametrize(("limit", "meets"), [(32, (3, 3)), (2, (4, 4))])
def test_a_requester_offers_every_step_of_its_way_up_to_its_candidates(limit, meets):
    # a 6-move way, 7 cells: with 32 candidates all are offered and the partner picks the
    # middle; with 2, every 4th cell and the last: (0, 0), (4, 4), (6, 6)
    b = make(strategy="rendezvous", max_candidates=limit)
    b.strategy.request(b.robots[0], 5, Links({0: cell(0, 0), 1: cell(6, 6)}))
    assert b.robots[0].meeting_cell == b.robots[1].meeting_cell == cell(*meets)


def test_an_explorer_at_the_post_itself_meets_there_with_robots_filling_cells():
    b = make(n=3, strategy="relay", meeting_pair=True)
    relay, r = b.robots[2], b.robots[0]
    post = cell(5, 5)
    relay.mode, relay.partner, relay.meeting_cell = Mode.TO_MEETING, None, post
    b.strategy.threshold(r, 5, Links({0: post, 1: START, 2: cell(5, 6)}))
    assert r.partner == 2 and r.meeting_cell == post and not r.path


def test_a_relays_explorer_at_a_silent_base_waits_as_in_base():
    b = make(n=3, strategy="relay", base_wait=4)
    r = b.robots[0]
    r.mode, r.path = Mode.TO_BASE, deque()
    b.strategy.travel(r, 6, Links({0: START, 1: START, 2: START}))
    assert r.base_wait_until == 10


def test_an_idle_relay_moves_its_post_when_the_way_round_its_left_out_cells_changes_it():
    b = make(n=3, strategy="relay")
    relay = b.robots[2]
    b.strategy.seen_at = {0: cell(7, 3)}
    straight = b.strategy._choose_post(relay, START)
    relay.mode, relay.partner, relay.meeting_cell = Mode.TO_MEETING, None, straight
    b.strategy.post[2] = straight
    leave_out(relay, [cell(x, y) for x in range(1, 4) for y in range(0, 3)])
    links = Links({0: cell(7, 3), 1: cell(6, 6), 2: straight})
    b.strategy.travel(relay, 0, links)
    moved = b.strategy._choose_post(relay, straight)
    assert moved != straight and relay.meeting_cell == moved
