"""The relay strategy's decisions one at a time, on an open map the robots know whole: which
way an explorer hands its data over, the meeting it agrees, where a relay posts itself, and
what a relay does after an exchange or a missed meeting."""

from __future__ import annotations

from collections import deque

import numpy as np
import pytest

from marsbullet.brain.events import BASE, EventKind
from marsbullet.brain.exploration.mission import ExplorationBrain, ExplorationConfig, Mode
from marsbullet.brain.exploration.strategies.relay import REPOST, RelayOptions

W = H = 12


def cell(x: int, y: int) -> int:
    return y * W + x


START = cell(0, 0)


def make(n: int = 3, **options) -> ExplorationBrain:
    options_ = RelayOptions(**options) if options else None
    return _brain(n, ExplorationConfig(strategy="relay", strategy_options=options_))


def _brain(n: int, cfg: ExplorationConfig) -> ExplorationBrain:
    rngs = [np.random.default_rng(k) for k in range(n)]
    b = ExplorationBrain(
        np.ones((H, W), dtype=bool), np.ones(W * H), n, START, cfg,
        np.ones(W * H, dtype=np.int64), rngs, kernels="numpy",
    )  # fmt: skip
    for r in b.robots:
        r.knowledge.known[:] = True
        r.knowledge.safe[:] = True
    return b


class Links:
    def __init__(self, cells: dict[int, int], long: bool = True, short=()) -> None:
        self.cells, self.long, self.short = cells, long, set(short)

    def position(self, k: int) -> int:
        return self.cells[k]

    def long_link(self, a: int, b: int) -> bool:
        return self.long

    def short_link(self, a: int, b: int) -> bool:
        return (a, b) in self.short or (b, a) in self.short

    def short_rate(self, a: int, b: int) -> float:
        return 1e9


def posted(b, relay: int, post: int) -> None:
    """The relay waits at (or drives to) ``post``, nobody coming."""
    r = b.robots[relay]
    r.mode, r.partner, r.meeting_cell, r.path = Mode.TO_MEETING, None, post, deque()
    b.strategy.post[relay] = post


# ---------------------------------------------------------------------- roles
def test_the_highest_numbered_robots_are_relays_and_start_at_the_base():
    b = make(n=3)
    assert b.strategy.relays == [2] and b.strategy.options == RelayOptions()
    assert b.robots[2].mode is Mode.TO_MEETING and b.robots[2].meeting_cell == START
    b = make(n=3, relays=5)  # at most robots - 1
    assert b.strategy.relays == [1, 2]
    assert [b.strategy.relay_of(e) for e in range(3)] == [1, 2, 1]


# ---------------------------------------------------------------------- threshold
def test_an_explorer_nearer_its_relays_post_than_the_base_meets_the_relay_there():
    b = make(n=3)
    post = cell(6, 6)
    posted(b, 2, post)
    links = Links({0: cell(9, 9), 1: START, 2: post})
    b.begin_tick(40)
    b.strategy.threshold(b.robots[0], 40, links)
    r, relay = b.robots[0], b.robots[2]
    assert r.mode is Mode.TO_MEETING and r.partner == 2 and relay.partner == 0
    assert list(r.path) == [cell(8, 8), cell(7, 7), post] and r.meeting_cell == post
    # the deadline: slack x the longer trip (4 cells with the start) + 20
    assert r.meeting_deadline == relay.meeting_deadline == 40 + int(2.0 * 4) + 20
    agreed = [e for e in b.drain_events() if e.kind is EventKind.MEETING_AGREED]
    assert [(e.robot, e.partner, e.cell, e.value) for e in agreed] == [(0, 2, post, post)]


def test_with_a_rover_filling_a_cell_the_explorer_stops_one_short_of_the_post():
    cfg = ExplorationConfig(strategy="relay", meeting_pair=True)
    b = _brain(3, cfg)
    post = cell(6, 6)
    posted(b, 2, post)
    b.strategy.threshold(b.robots[0], 40, Links({0: cell(9, 9), 1: START, 2: post}))
    r = b.robots[0]
    assert list(r.path) == [cell(8, 8), cell(7, 7)] and r.meeting_cell == cell(7, 7)
    assert b.robots[2].meeting_cell == post


def explorer_with_a_relay_that_cannot_take_it(why: str):
    """Explorer 0 at (9, 9), relay 2 posted at (6, 6), and ``why`` the relay will not do."""
    b = make(n=3)
    post = cell(6, 6)
    posted(b, 2, post)
    links = Links({0: cell(9, 9), 1: START, 2: post})
    relay = b.robots[2]
    if why == "post as far as the base":
        links.cells[0] = cell(3, 6)  # 6 moves to the post's side... and 6 to the base
        posted(b, 2, cell(9, 6))
    elif why == "relay busy":
        relay.partner = 1
    elif why == "relay driving to the base":
        relay.mode = Mode.TO_BASE
    elif why == "no long link":
        links.long = False
    else:
        b.robots[0].knowledge.safe[post] = False
    return b, links


@pytest.mark.parametrize(
    "why", ["post as far as the base", "relay busy", "relay driving to the base", "no long link",
            "post not safe"],
)  # fmt: skip
def test_an_explorer_goes_to_the_base_when_the_relay_cannot_take_its_data(why):
    b, links = explorer_with_a_relay_that_cannot_take_it(why)
    relay = b.robots[2]
    b.strategy.threshold(b.robots[0], 40, links)
    r = b.robots[0]
    assert r.mode is Mode.TO_BASE and list(r.path)[-1] == START and r.partner is None
    assert relay.partner == (1 if why == "relay busy" else None)


@pytest.mark.parametrize("why", ["relay busy", "no long link", "post not safe"])
def test_an_explorer_with_no_way_to_the_base_either_retries_later(why):
    b, links = explorer_with_a_relay_that_cannot_take_it(why)
    r = b.robots[0]
    r.knowledge.safe[:] = False
    r.knowledge.safe[cell(9, 9)] = True
    b.strategy.threshold(r, 40, links)
    assert r.mode is Mode.EXPLORE and r.retry_at == 40 + b.config.retry_interval


# ---------------------------------------------------------------------- meetings and trips
def test_a_missed_meeting_is_aborted_after_its_deadline_and_the_relay_returns_to_its_post():
    b = make(n=3)
    post = cell(6, 6)
    posted(b, 2, post)
    links = Links({0: cell(9, 9), 1: START, 2: post})
    b.strategy.threshold(b.robots[0], 40, links)
    deadline = b.robots[0].meeting_deadline
    links.cells[2] = cell(5, 5)  # the relay wandered a step off
    for robot in (b.robots[0], b.robots[2]):
        b.strategy.travel(robot, deadline, links)
    assert b.robots[0].mode is Mode.TO_MEETING and b.counters.aborted == 0  # not yet
    b.strategy.travel(b.robots[0], deadline + 1, links)
    assert b.counters.aborted == 1
    assert b.robots[0].mode is Mode.EXPLORE and not b.robots[0].path
    relay = b.robots[2]
    assert relay.mode is Mode.TO_MEETING and relay.partner is None
    assert list(relay.path) == [post] and relay.meeting_cell == post


def test_a_relay_with_data_drives_to_the_base_then_back_out_to_its_post():
    b = make(n=3)
    post = cell(4, 4)
    posted(b, 2, post)
    links = Links({0: cell(5, 5), 1: START, 2: post}, short={(0, 2)})
    b.ledger.holders[cell(9, 9)] = b.ledger.bit(0)  # robot 0 alone holds it
    b.strategy.threshold(b.robots[0], 40, links)
    b.robots[0].path.clear()
    b.strategy.travel(b.robots[0], 41, links)  # the link is up: they exchange
    relay = b.robots[2]
    assert relay.mode is Mode.TO_BASE
    assert list(relay.path) == [cell(3, 3), cell(2, 2), cell(1, 1), START]
    assert b.robots[0].mode is Mode.EXPLORE
    # at the base: it hands the data over, and drives out to its post again
    links.cells[2], links.short = START, {(2, BASE)}
    b.strategy.travel(relay, 45, links)
    assert int(b.ledger.holders[cell(9, 9)]) & int(b.ledger.base_bit)
    assert relay.mode is Mode.TO_MEETING and list(relay.path)[-1] == post
    assert b.strategy.travel(relay, 46, Links({0: START, 1: START, 2: START})) is None


def test_a_relay_that_cannot_plan_to_the_base_goes_back_to_its_post():
    b = make(n=3)
    post = cell(4, 4)
    posted(b, 2, post)
    links = Links({0: cell(5, 5), 1: START, 2: post}, short={(0, 2)})
    b.strategy.threshold(b.robots[0], 40, links)
    b.robots[2].avoid = np.ones(W * H, dtype=bool)  # it leaves every cell out but its own
    b.strategy.travel(b.robots[0], 41, links)
    relay = b.robots[2]
    assert relay.mode is Mode.TO_MEETING and relay.meeting_cell == post and relay.partner is None


# ---------------------------------------------------------------------- posts
def test_an_idle_relay_hears_its_explorers_every_repost_ticks_and_moves_its_post_out():
    b = make(n=4, relays=2)  # relays 2 and 3: relay 2 serves explorer 0, relay 3 explorer 1
    posted(b, 2, START)
    links = Links({0: cell(10, 4), 1: cell(2, 10), 2: START, 3: START})
    relay = b.robots[2]
    relay.retry_at = 30
    b.strategy.travel(relay, 29, links)
    assert b.strategy.seen_at == {} and relay.retry_at == 30  # not yet
    b.strategy.travel(relay, 30, links)
    assert relay.retry_at == 30 + REPOST
    assert b.strategy.seen_at == {0: cell(10, 4)}  # its own explorer only
    # halfway along the route from the base to its explorer's (10, 4)
    route = b.planner.route(START, cell(10, 4), relay.knowledge.safe)
    assert len(route) == 11
    post = route[5]
    assert relay.meeting_cell == post and list(relay.path)[-1] == post
    assert b.strategy.post[2] == post


def test_an_idle_relay_at_the_base_takes_the_bases_map_first():
    b = make(n=3)
    posted(b, 2, START)
    links = Links({0: cell(10, 4), 1: cell(2, 10), 2: START}, short={(2, BASE)})
    b.base.known[cell(7, 7)] = True
    b.robots[2].knowledge.known[cell(7, 7)] = False
    b.strategy.travel(b.robots[2], 0, links)
    assert b.robots[2].knowledge.known[cell(7, 7)]
    assert b.robots[2].mode is Mode.TO_MEETING
    assert b.robots[2].meeting_cell == b.strategy.post[2] != START


def test_a_lost_explorer_or_one_out_of_long_range_is_not_heard():
    b = make(n=3)
    posted(b, 2, START)
    b.lost(0)
    b.strategy.travel(b.robots[2], 0, Links({0: cell(10, 4), 1: cell(2, 10), 2: START}))
    assert b.strategy.seen_at == {1: cell(2, 10)}
    b = make(n=3)
    posted(b, 2, START)
    b.strategy.travel(b.robots[2], 0, Links({0: cell(10, 4), 1: cell(2, 10), 2: START}, False))
    assert b.strategy.seen_at == {}


@pytest.mark.parametrize("reach, at", [(0.5, (4, 4)), (1.0, (8, 8)), (0.25, (2, 2))])
def test_a_post_lies_its_reach_of_the_way_to_the_explorers_centre(reach, at):
    b = make(n=4, relays=1, reach=reach)  # relay 3 serves explorers 0, 1 and 2
    b.strategy.seen_at = {0: cell(8, 11), 1: cell(11, 8), 2: cell(5, 5)}  # centre (8, 8)
    assert b.strategy._choose_post(b.robots[3], START) == cell(*at)


def test_the_centre_is_the_nearest_safe_cell_to_the_mean_position():
    b = make(n=3)
    b.strategy.seen_at = {0: cell(10, 2), 1: cell(2, 2)}  # served by relay 2: (6, 2)
    relay = b.robots[2]
    relay.knowledge.safe[cell(6, 2)] = False  # the centre itself is not safe: (5|7, 2)
    post = b.strategy._choose_post(relay, START)
    # of the four safe cells next to it, (6, 1) comes first; half of its 6 moves from the base
    route = b.planner.route(START, cell(6, 1), relay.knowledge.safe)
    assert len(route) == 7 and post == route[3] == cell(3, 0)
