"""The brain's answers to the body's reports (blocked, yielded, lost, stranded), its stall
reasons and figures, and the data ledger's partial copies, each checked on a small open map
against what the docstrings promise."""

from __future__ import annotations

import math
from collections import deque

import numpy as np
import pytest

from marsbullet.brain.events import EventKind
from marsbullet.brain.exploration.knowledge import DataLedger
from marsbullet.brain.exploration.mission import ExplorationBrain, ExplorationConfig, Mode

W = H = 8


def cell(x: int, y: int) -> int:
    return y * W + x


START = cell(0, 0)


def make(n: int = 2, strategy: str = "base", know: bool = True, **config) -> ExplorationBrain:
    cfg = ExplorationConfig(strategy=strategy, **config)
    rngs = [np.random.default_rng(k) for k in range(n)]
    b = ExplorationBrain(
        np.ones((H, W), dtype=bool), np.ones(W * H), n, START, cfg,
        np.ones(W * H, dtype=np.int64), rngs, kernels="numpy",
    )  # fmt: skip
    for r in b.robots if know else ():  # the whole map known and safe: plans are routes only
        r.knowledge.known[:] = True
        r.knowledge.safe[:] = True
    return b


def events(b, kind):
    return [e for e in b.drain_events() if e.kind is kind]


class Spy:
    """Records the calls of one strategy method (and still makes them)."""

    def __init__(self, b, name: str) -> None:
        self.calls: list[tuple] = []
        real = getattr(b.strategy, name)

        def method(*args):
            self.calls.append(args)
            return real(*args)

        setattr(b.strategy, name, method)


# ---------------------------------------------------------------------- blocked / _avoid
def test_a_blocked_cell_is_reported_left_out_for_a_doubling_cooldown_then_given_up():
    b = make(block_cooldown=10, block_retries=3)
    r = b.robots[0]
    here, bad = cell(3, 3), cell(4, 3)
    for failures, now in ((1, 5), (2, 7)):
        b.begin_tick(now)
        r.path = deque([bad, cell(5, 3)])
        b.blocked(0, here)
        assert [(e.robot, e.cell) for e in events(b, EventKind.BLOCKED)] == [(0, bad)]
        assert r.failures[bad] == failures and r.avoid[bad]
        assert r.avoid_until[bad] == now + 10 * 2 ** (failures - 1)  # 15, then 27
        assert not r.path and b.counters.blocked == failures
    assert not b.given_up.any()
    b.begin_tick(9)
    r.path = deque([bad])
    b.blocked(0, here)
    assert r.avoid_until[bad] == math.inf and b.given_up[bad]
    # an open map: nothing lies behind the cell, only the cell itself is out of reach
    assert np.flatnonzero(b.unreachable).tolist() == [bad]


def test_a_blocked_report_with_no_path_names_where_the_robot_stands():
    b = make()
    b.begin_tick(3)
    b.blocked(1, cell(2, 2))
    assert [(e.tick, e.robot, e.cell) for e in events(b, EventKind.BLOCKED)] == [(3, 1, cell(2, 2))]
    assert b.robots[1].avoid is None  # nothing to leave out


def test_a_travelling_robot_blocked_gets_a_new_route_round_the_cell():
    b = make(strategy="base")
    r = b.robots[0]
    here, bad = cell(4, 0), cell(3, 0)
    r.mode = Mode.TO_BASE
    r.path = deque([bad, cell(2, 0), cell(1, 0), START])
    b.blocked(0, here)
    # round the cell along the second row (no diagonal cuts the left-out cell's corner),
    # starting next to where the robot stands
    assert list(r.path) == [cell(4, 1), cell(3, 1), cell(2, 1), cell(1, 1), START]
    assert r.mode is Mode.TO_BASE


def test_a_travelling_robot_with_no_route_left_drops_its_transfer():
    b = make(strategy="base")
    r = b.robots[0]
    r.mode = Mode.TO_BASE
    r.knowledge.safe[:] = False  # nowhere safe to drive
    here = cell(5, 5)
    r.knowledge.safe[here] = True
    no_route = Spy(b, "no_route")
    b.blocked(0, here)
    assert no_route.calls == [(r,)] and r.mode is Mode.EXPLORE and not r.path


def test_a_robot_that_keeps_giving_way_goes_round():
    b = make(yield_limit=3, block_cooldown=10)
    r = b.robots[0]
    r.mode = Mode.TO_BASE
    here, nxt = cell(4, 0), cell(3, 0)
    b.begin_tick(20)
    for _ in range(3):
        r.path = deque([nxt, cell(2, 0), cell(1, 0), START])
        b.yielded(0, nxt, here)
    assert b.counters.yielded == 3 and r.yields == 0
    assert [e.cell for e in events(b, EventKind.YIELDED)] == [nxt] * 3
    assert r.avoid[nxt] and r.avoid_until[nxt] == 30 and nxt not in r.path
    assert list(r.path)[-1] == START and not r.failures  # not a terrain failure
    # a longer wait already set (an earlier blocked report) is kept
    r.avoid_until[nxt] = 99
    for _ in range(3):
        r.path = deque([nxt, cell(2, 0), cell(1, 0), START])
        b.yielded(0, nxt, here)
    assert r.avoid_until[nxt] == 99


def test_giving_way_with_no_cooldown_leaves_the_cell_out_until_now():
    b = make(yield_limit=1, block_cooldown=0)
    r = b.robots[0]
    r.mode, r.path = Mode.TO_BASE, deque([cell(3, 0), cell(2, 0), cell(1, 0), START])
    b.yielded(0, cell(3, 0), cell(4, 0))
    assert r.avoid_until[cell(3, 0)] == 0


# ---------------------------------------------------------------------- lost
def test_a_lost_robot_takes_what_only_it_held_and_the_first_loss_fixes_the_moves():
    b = make(n=3, know=False)
    b.sense(0, np.array([cell(1, 1), cell(2, 1)]))
    b.sense(1, np.array([cell(2, 1), cell(3, 1)]))
    b.sense(2, np.array([cell(4, 1)]))
    seen = b.accessible_seen
    for k, moves in enumerate((4, 5, 6)):
        b.robots[k].moves = moves
    lost = Spy(b, "lost")
    b.robots[0].partner = 1
    b.lost(0)
    assert not b.team_seen[cell(1, 1)] and b.team_seen[cell(2, 1)]
    assert b.robots[0].cells_lost == 1 and b.accessible_seen == seen - 1
    assert b.moves_at_first_loss == 15
    assert [(e.robot, e.value) for e in events(b, EventKind.LOST)] == [(0, 1)]
    assert b.robots[0].partner is None and b.robots[0].mode is Mode.LOST
    b.robots[1].moves = 50
    b.lost(1)
    assert b.moves_at_first_loss == 15  # the first loss's, not the second's
    assert b.lost_order == [0, 1] and b.active_robots() == [2]
    assert b.loss_stats()["extra_moves_after_loss"] == 4 + 50 + 6 - 15
    assert lost.calls == [(0,), (1,)]


# ---------------------------------------------------------------------- stranded
class Here:
    def __init__(self, cells: dict[int, int]) -> None:
        self.cells = cells

    def position(self, k: int) -> int:
        return self.cells[k]

    def short_link(self, a, b):
        return False

    def long_link(self, a, b):
        return False


def pocket(b, k: int, here: int) -> None:
    """Robot k at ``here`` with every neighbour given up: no plan, no way out."""
    r = b.robots[k]
    r.no_plan = True
    r.avoid = np.zeros(W * H, dtype=bool)
    x, y = here % W, here // W
    for dx in (-1, 0, 1):
        for dy in (-1, 0, 1):
            c = cell(x + dx, y + dy)
            if c != here:
                r.avoid[c] = True
                r.avoid_until[c] = math.inf


def test_a_robot_with_no_way_out_is_stranded_and_the_others_are_not():
    b = make(n=4)
    here = cell(5, 5)
    for k in range(4):
        pocket(b, k, here)
    b.robots[0].avoid_until[cell(4, 4)] = 40  # one comes back soon: it may drive out then
    b.robots[1].avoid[cell(4, 5)] = False  # a way out: it may drive home
    b.begin_tick(7)
    b._find_stranded(Here({0: here, 1: here, 2: here, 3: here}))
    assert b.stranded == [2, 3] and b.robots[2].mode is Mode.STRANDED
    stranded = events(b, EventKind.STRANDED)
    assert [(e.robot, e.cell) for e in stranded] == [(2, here), (3, here)]
    assert b.take_halted() == [2, 3] and b.active_robots() == [0, 1]
    assert b.robots[0].mode is Mode.EXPLORE and b.robots[1].mode is Mode.EXPLORE


@pytest.mark.parametrize("why", ["plan", "mode", "path", "avoid"])
def test_a_robot_is_not_stranded_while_it_has_a_plan_a_trip_a_path_or_no_left_out_cells(why):
    b = make(n=2)
    here = cell(5, 5)
    pocket(b, 0, here)
    pocket(b, 1, here)
    r = b.robots[0]
    if why == "plan":
        r.no_plan = False
    elif why == "mode":
        r.mode = Mode.TO_BASE
    elif why == "path":
        r.path = deque([cell(6, 6)])
    else:
        r.avoid = None
    b._find_stranded(Here({0: here, 1: here}))
    assert b.stranded == [1]  # robot 0 is passed over, robot 1 after it still found


def test_the_stall_reasons():
    b = make(n=2, stall_ticks=5)
    b._last_progress = 3
    b._tick = 8
    assert b.stall_reason() == ""
    b._tick = 9
    assert b.stall_reason() == "no robot moved or exchanged for 5 ticks"
    b._tick = 0
    b.lost(0)
    b.robots[1].mode, b._active, b.stranded = Mode.STRANDED, [], [1]
    assert b.stall_reason() == "every robot lost or stranded"
    b.lost_order = []
    assert b.stall_reason() == "every robot stranded"
    b.accessible_seen = b.accessible_total
    assert b.stall_reason() == ""  # done


# ---------------------------------------------------------------------- queries
def test_transfer_figures_are_rounded_to_their_stated_places():
    b = make(unit_bytes=1.0 / 3.0, tick_seconds=3.0 / 7.0)
    b.counters.units_moved = 2.0 / 3.0
    b.counters.exchange_ticks = 1.0 / 3.0
    stats = b.transfer_stats()
    assert stats["units_moved"] == 0.666667
    assert stats["bytes_moved"] == 0.222
    assert stats["exchange_seconds"] == 0.142857


def test_a_robots_view_and_its_read_only_known_mask():
    b = make()
    r = b.robots[1]
    r.partner, r.new_data, r.target, r.mode = 0, 17, cell(3, 3), Mode.TO_MEETING
    view = b.robot_view(1)
    assert (view.mode, view.target, view.partner, view.new_data) == (
        "to_meeting",
        cell(3, 3),
        0,
        17,
    )
    assert view.known_cells == W * H
    mask = b.known_mask(1)
    assert mask.all() and not mask.flags.writeable
    with pytest.raises(ValueError):
        mask[0] = False


# ---------------------------------------------------------------------- the data ledger
def test_partial_copies_save_their_share_of_unique_data_and_count_for_the_base():
    led = DataLedger(np.array([4, 3, 2, 5]), 2, "numpy")
    b0, b1, top = int(led.bit(0)), int(led.bit(1)), int(led.base_bit)
    led.holders[0] = b0  # robot 0 alone
    led.holders[1] = b1  # robot 1 alone
    led.holders[2] = b0 | b1  # both robots: at risk with neither
    led.holders[3] = top  # the base
    # the best partial copy first: a later, smaller one must not replace it
    led.partial = {(0, top): 2.5, (0, b1): 1.5, (1, top): 0.5, (2, top): 1.0}
    unique, base = led.unique_and_base()
    # robot 0: cell 0 less its best partial copy (2.5); robot 1: cell 1 less 0.5
    assert unique.tolist() == [1.5, 2.5]
    assert base == 5 + 2.5 + 0.5 + 1.0
    assert led.unique_per_robot().tolist() == [1.5, 2.5]
    assert led.arrived(0, b0) == 4.0 and led.arrived(0, b1) == 1.5 and led.arrived(1, b0) == 0.0
    # robot 1 is lost: the cells only it held come back, its partial copies go with it
    assert led.drop(1).tolist() == [1]
    assert led.partial == {(0, top): 2.5, (1, top): 0.5, (2, top): 1.0}
    assert int(led.holders[2]) == b0


def test_a_cell_arrives_whole_when_its_last_unit_does():
    led = DataLedger(np.array([3]), 1, "numpy")
    top = int(led.base_bit)
    assert not led.receive(0, top, 2.0) and led.partial == {(0, top): 2.0}
    assert led.receive(0, top, 1.0) and not led.partial and int(led.holders[0]) == top


# ---------------------------------------------------------------------- a policy's orders
def test_a_policys_base_order_sends_the_robot_to_the_base_or_retries_with_no_route():
    from marsbullet.brain.exploration.state import Order

    b = make(strategy="base", goals="policy")
    links = Here({0: cell(5, 5), 1: cell(6, 6)})
    b.begin_tick(12)
    b.order(0, Order.BASE)
    r1 = b.robots[1]
    r1.knowledge.safe[:] = False  # robot 1 cannot plan a way back
    r1.knowledge.safe[cell(6, 6)] = True
    b.order(1, Order.BASE)
    b.carry_out_orders(links)
    assert b.robots[0].mode is Mode.TO_BASE and list(b.robots[0].path)[-1] == START
    assert r1.mode is Mode.EXPLORE and r1.retry_at == 12 + b.config.retry_interval


def test_a_policys_meeting_order_makes_a_request():
    from marsbullet.brain.exploration.state import Order

    b = make(strategy="rendezvous", goals="policy")
    b.begin_tick(3)
    b.order(0, Order.MEETING)
    b.carry_out_orders(Here({0: cell(5, 5), 1: cell(6, 6)}))
    assert b.counters.requests == 1
