"""The rendezvous strategy's link meetings against a brute-force search, the close-in step of
a link meeting whose link is not up, and the planner's move counts they rest on."""

from __future__ import annotations

from collections import deque

import numpy as np
import pytest

from marsbullet.brain.exploration.mission import ExplorationBrain, ExplorationConfig, Mode
from marsbullet.brain.planner import Planner
from tests.brain.test_brain_orders import Links


def brain(passable: np.ndarray, meeting_link=None, **config) -> ExplorationBrain:
    h, w = passable.shape
    cfg = ExplorationConfig(strategy="rendezvous", meeting="link", **config)
    rngs = [np.random.default_rng(k) for k in range(2)]
    b = ExplorationBrain(
        passable, np.where(passable.reshape(-1), 1.0, np.inf), 2, 0, cfg,
        np.ones(w * h, dtype=np.int64), rngs, kernels="numpy", meeting_link=meeting_link,
    )  # fmt: skip
    for r in b.robots:
        r.knowledge.known[:] = True
        r.knowledge.safe[:] = passable.reshape(-1)
    return b


def oracle(b, offers: dict[int, int], there: int, safe: np.ndarray, link, pair: bool):
    """Every (offered a, partner's b) pair: b reachable, within the meeting range of a, the
    link up (and b != a when robots fill a cell); the least (max, sum) of the two arrivals,
    ties to the cheaper, then lower, offer and then the nearer, then lower, cell b."""
    h, w = b.shape
    dist = b.planner.moves_from(there, safe)
    rng = b.config.meeting_range
    best = None
    for a, cost_a in offers.items():
        for c in range(w * h):
            if dist[c] < 0 or (pair and c == a) or not link(a, c):
                continue
            if (a % w - c % w) ** 2 + (a // w - c // w) ** 2 > rng**2 + 1e-9:
                continue
            d = int(dist[c])
            key = (max(cost_a, d), cost_a + d, cost_a, a, d, c)
            if best is None or key < best:
                best = key
    return None if best is None else (best[3], best[5])


@pytest.mark.parametrize("seed", range(40))
def test_a_link_meeting_is_the_best_pair_a_brute_force_search_finds(seed):
    rng = np.random.default_rng(seed)
    h, w = int(rng.integers(4, 9)), int(rng.integers(4, 9))
    passable = rng.random((h, w)) > 0.25
    pair = bool(rng.integers(2))
    salt = int(rng.integers(1 << 30))

    def link(a: int, c: int) -> bool:  # up for a fixed random half of the pairs
        return (a * 7919 + c * 104729 + salt) % 3 != 0

    b = brain(passable, meeting_link=link, meeting_pair=pair,
              meeting_range=float(rng.choice([1.0, 1.5, 2.0, 3.0])))  # fmt: skip
    cells = np.flatnonzero(passable.reshape(-1))
    there = int(rng.choice(cells))
    # offers in a random order, costs with ties (the order must not matter)
    chosen = rng.choice(cells, size=min(len(cells), int(rng.integers(1, 7))), replace=False)
    offers = {int(a): int(rng.integers(0, 4)) for a in chosen}
    routes = {a: [a] for a in offers}
    safe = b.robots[1].knowledge.safe
    got = b.strategy._link_meeting(offers, routes, there, safe)
    want = oracle(b, offers, there, safe, link, pair)
    if want is None:
        assert got is None
        return
    a, c, route_a, route_p = got
    assert (a, c) == want
    assert route_a == routes[a] and route_p[0] == there and route_p[-1] == c
    assert len(route_p) - 1 == b.planner.moves_from(there, safe)[c]


def test_the_planner_counts_moves_to_every_cell_and_minus_one_where_it_cannot_go():
    passable = np.array([
        [1, 1, 1, 0, 1],
        [1, 0, 1, 0, 1],
        [1, 1, 1, 0, 1],
    ], dtype=bool)  # fmt: skip
    p = Planner(passable.shape, np.ones(passable.size), "numpy")
    got = p.moves_from(0, passable.reshape(-1)).reshape(passable.shape)
    # round the blocked centre (no diagonal cuts its corners); the right column walled off
    assert got.tolist() == [
        [0, 1, 2, -1, -1],
        [1, -1, 3, -1, -1],
        [2, 3, 4, -1, -1],
    ]


# ---------------------------------------------------------------------- closing in
def waiting(b, cells: tuple[int, int], deadline: int = 100) -> None:
    for k in (0, 1):
        r = b.robots[k]
        r.mode, r.partner, r.meeting_cell = Mode.TO_MEETING, 1 - k, cells[k]
        r.meeting_deadline, r.path = deadline, deque()


@pytest.mark.parametrize("pair", [False, True])
def test_partners_of_a_link_meeting_with_no_link_close_in_lower_id_first(pair):
    w = 8
    b = brain(np.ones((1, w), dtype=bool), meeting_pair=pair)
    waiting(b, (1, 5))
    links = Links({0: 1, 1: 5})
    b.strategy.travel(b.robots[1], 10, links)  # the higher id waits
    assert not b.robots[1].path and b.robots[1].meeting_cell == 5
    b.strategy.travel(b.robots[0], 10, links)
    r = b.robots[0]
    assert list(r.path) == ([2, 3, 4] if pair else [2, 3, 4, 5])
    assert r.meeting_cell == (4 if pair else 5)
    assert b.counters.aborted == 0


@pytest.mark.parametrize("why", ["next to it", "own path", "partner's path", "partner gone"])
def test_no_closing_in_when_next_to_the_partner_or_either_still_drives(why):
    b = brain(np.ones((1, 8), dtype=bool))
    cells = (4, 5) if why == "next to it" else (1, 5)
    waiting(b, cells)
    r, p = b.robots
    if why == "own path":
        r.path = deque([2])
    elif why == "partner's path":
        p.path = deque([4])
    elif why == "partner gone":
        p.mode = Mode.EXPLORE
    before = list(r.path)
    b.strategy._close_in(r, p, Links({0: cells[0], 1: cells[1]}))
    assert list(r.path) == before and r.meeting_cell == cells[0]


def test_the_deadline_tick_itself_still_waits():
    b = brain(np.ones((1, 8), dtype=bool))
    waiting(b, (4, 5), deadline=30)
    links = Links({0: 4, 1: 5})
    b.strategy.travel(b.robots[0], 30, links)
    assert b.counters.aborted == 0 and b.robots[0].mode is Mode.TO_MEETING
    b.strategy.travel(b.robots[0], 31, links)
    assert b.counters.aborted == 1 and b.robots[0].mode is Mode.EXPLORE


def test_the_best_meeting_may_be_cell_zero_and_none_is_none():
    passable = np.ones((3, 3), dtype=bool)
    p = Planner(passable.shape, np.ones(9), "numpy")
    safe = passable.reshape(-1)
    assert p.best_meeting(8, safe, {0: 0.0, 8: 5.0}) == 0  # max(2, 0) < max(0, 5)
    walled = safe.copy()
    walled[[1, 3, 4]] = False  # cell 0 cut off from 8
    assert p.best_meeting(8, walled, {0: 0.0}) is None
