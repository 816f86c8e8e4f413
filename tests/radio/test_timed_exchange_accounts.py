"""The transfer ledger's accounts, unit by unit: how a timed exchange ends (complete or cut
short) for both ends, who is credited with delivering data, and what each end sent."""

from __future__ import annotations

import numpy as np
import pytest

from marsbullet.brain.events import BASE, EventKind
from marsbullet.brain.exploration.mission import Mode
from tests.radio.test_timed_exchange import START, Links, brain, meet, run_ticks


def spy_exchanged(b) -> list[tuple]:
    """Record the strategy's ``exchanged`` calls (and still make them)."""
    calls: list[tuple] = []
    real = b.strategy.exchanged

    def exchanged(r, p, complete):
        calls.append((r, p, complete))
        return real(r, p, complete)

    b.strategy.exchanged = exchanged
    return calls


def agree(b) -> None:
    """A meeting agreed between robots 0 and 1 (both already on their cells)."""
    r, p = b.robots[0], b.robots[1]
    b.meetings.agree(r, p, (START, START + 1), ([START], [START + 1]), 10**6)


def of_kind(events, kind):
    return [e for e in events if e.kind is kind]


def test_a_cut_short_exchange_leaves_both_ends_exploring_with_what_they_did_not_send():
    b = brain({1: 4, 2: 4, 3: 4})
    calls = spy_exchanged(b)
    agree(b)
    r, p = b.robots
    r.new_data, p.new_data = 9, 0
    for robot in (r, p):
        robot.base_wait_until = 7
    b.drain_events()
    # 10/3 units a tick, up for one tick only: 3.333... units of cell 1 move, then it drops
    run_ticks(b, Links(rate=10 / 3, up=lambda tick: tick <= 1), until_done=False, limit=2)
    cut = of_kind(b.drain_events(), EventKind.PARTIAL_EXCHANGE)
    assert [(e.tick, e.robot, e.partner, e.value) for e in cut] == [(2, 0, 1, 3.333333)]
    assert b.counters.partial_exchanges == 1 and b.counters.exchanges == 0
    assert b.counters.units_moved == pytest.approx(10 / 3)
    assert b.meetings.log[0].end == "cut_short" and b.meetings.log[0].ended == 2
    for robot in (r, p):
        assert robot.mode is Mode.EXPLORE and robot.partner is None
        assert robot.meeting_cell == -1 and robot.base_wait_until == -1
        assert not robot.path and robot.retry_at == 2 + b.config.retry_interval
    # what an end sent is no longer new: 9 - int(3.33) for the sender, the receiver stays at 0
    assert (r.new_data, p.new_data) == (6, 0)
    assert calls == [(r, p, False)]
    # a second cut-short exchange counts as a second one
    agree(b)
    run_ticks(b, Links(rate=1.0, up=lambda tick: tick <= 1), until_done=False, limit=2)
    assert b.counters.partial_exchanges == 2


def test_a_completed_exchange_is_reported_with_its_units_and_merges_the_maps():
    b = brain({1: 4, 2: 4})
    calls = spy_exchanged(b)
    agree(b)
    r, p = b.robots
    # known cells without data travel as in the paper's exchange, both ways
    r.knowledge.known[40] = True
    p.knowledge.known[50] = True
    b.drain_events()
    run_ticks(b, Links(rate=10 / 3))  # 3 ticks: 3.33 + 3.33 + 1.33 units
    done = of_kind(b.drain_events(), EventKind.EXCHANGE)
    assert [(e.robot, e.partner, e.value) for e in done] == [(0, 1, 8.0)]
    assert b.counters.exchanges == 1 and b.counters.partial_exchanges == 0
    assert b.counters.exchange_ticks == pytest.approx(2 + 4 / 3 / (10 / 3))
    assert p.knowledge.known[40] and r.knowledge.known[50]
    assert b.meetings.log[0].end == "met"
    assert calls == [(r, p, True)]
    assert r.delivered == 8 and p.delivered == 0  # robot 0 alone held both cells


def test_the_units_of_a_completed_exchange_after_a_cut_short_one_are_reported_rounded():
    b = brain({1: 4, 2: 4})
    agree(b)
    run_ticks(b, Links(rate=10 / 3, up=lambda tick: tick <= 1), until_done=False, limit=2)
    b.drain_events()
    agree(b)
    run_ticks(b, Links(rate=10 / 3))
    done = of_kind(b.drain_events(), EventKind.EXCHANGE)
    assert [e.value for e in done] == [round(8 - 10 / 3, 6)] == [4.666667]


def test_a_link_that_moves_nothing_ends_the_exchange_at_once():
    b = brain({1: 4})
    calls = spy_exchanged(b)
    meet(b)
    run_ticks(b, Links(rate=0.0), until_done=False, limit=1)
    assert b.counters.partial_exchanges == 1 and b.counters.units_moved == 0
    assert not b.transfers.timed and b.robots[0].mode is Mode.EXPLORE
    assert calls == [(b.robots[0], b.robots[1], False)]


def test_a_link_slower_than_a_unit_a_tick_still_moves_data():
    b = brain({1: 2})
    meet(b)
    run_ticks(b, Links(rate=0.5), until_done=False, limit=2)
    assert b.transfers.timed[0].units == pytest.approx(1.0)  # the counters: when it ends
    assert b.robots[0].mode is Mode.EXCHANGING
    ticks = run_ticks(b, Links(rate=0.5))
    assert ticks == 2 and b.counters.exchanges == 1
    assert b.counters.exchange_ticks == pytest.approx(4.0)


def test_each_end_is_charged_what_it_sent_when_both_send():
    b = brain({1: 2, 2: 2})
    b.sense(1, np.array([10, 11], dtype=np.int64))  # robot 1 alone holds two 1-unit cells
    meet(b)
    r, p = b.robots
    r.new_data, p.new_data = 5, 3
    # the order: cell 1 to robot 1, cell 10 to robot 0, cell 2 to robot 1, cell 11 to robot 0;
    # one tick at 5 units moves the first three: robot 0 sent 4 units, robot 1 sent 1
    run_ticks(b, Links(rate=5.0, up=lambda tick: tick <= 1), until_done=False, limit=2)
    assert (r.new_data, p.new_data) == (1, 2)
    assert (r.delivered, p.delivered) == (4, 1)
    led = b.ledger
    assert int(led.holders[2]) & int(led.bit(1)) and not int(led.holders[11]) & int(led.bit(0))
    assert r.knowledge.known[10] and not r.knowledge.known[11]
    # a cell's map knowledge travels with its data: known, and known safe, from the sender's
    assert p.knowledge.known[1] and p.knowledge.safe[1] and r.knowledge.safe[10]


def test_only_the_end_that_alone_held_a_cell_is_credited_with_delivering_it():
    # robot 1 alone holds cell 5, both robots hold cell 6, robot 0 alone holds cell 7
    b = brain({7: 3}, strategy="base")
    b.sense(1, np.array([5], dtype=np.int64))
    b.sense(0, np.array([6], dtype=np.int64))
    b.sense(1, np.array([6], dtype=np.int64))
    links = Links(rate=100.0)

    def to_base(k: int) -> None:
        links.cells[k] = START
        b.robots[k].mode = Mode.TO_BASE
        tick = links.tick
        while b.robots[k].mode is not Mode.EXPLORE and tick < links.tick + 20:
            tick += 1
            b.begin_tick(tick)
            b.communicate(tick, links)
        links.tick = tick
        links.cells[k] = START + 9  # off again

    links.cells[0] = links.cells[1] = START + 9
    to_base(1)  # robot 1 hands cells 5 and 6 to the base: only 5 was its alone
    assert b.robots[1].delivered == 1 and b.robots[0].delivered == 0
    to_base(0)  # robot 0 hands cell 7 over, and gets cells 5 and 6 from the base
    assert b.robots[0].delivered == 3  # cell 6 was not its alone, and the base's are not
    assert b.robots[1].delivered == 1  # what the base sends on credits no robot
    assert b.ledger.held_by(None) == 5 and b.ledger.held_by(0) == 5
    assert BASE not in (e.robot for e in b.drain_events())


def test_a_partial_exchange_with_the_base_frees_the_robot():
    b = brain({1: 4, 2: 4}, strategy="base")
    calls = spy_exchanged(b)
    links = Links(rate=2.0, up=lambda tick: tick <= 1)
    b.robots[0].mode = Mode.TO_BASE
    run_ticks(b, links, until_done=False, limit=2)
    assert b.counters.partial_exchanges == 1
    assert b.robots[0].mode is Mode.EXPLORE
    assert calls == [(b.robots[0], None, False)]
    cut = of_kind(b.drain_events(), EventKind.PARTIAL_EXCHANGE)
    assert [(e.robot, e.partner, e.value) for e in cut] == [(0, BASE, 2.0)]
