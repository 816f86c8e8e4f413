"""Meetings as agreed and logged, requests declined, the meeting cell a pair of rovers shares,
the paper's instantaneous exchange and the base's wait, on small open maps."""

from __future__ import annotations

from collections import deque

import numpy as np
import pytest

from marsbullet.brain.events import BASE, EventKind
from marsbullet.brain.exploration.meetings import Meeting
from marsbullet.brain.exploration.mission import Mode
from tests.brain.test_brain_orders import Links, leave_out
from tests.brain.test_brain_reports import START, Spy, W, cell, events, make


def test_euclid_is_the_distance_between_cell_centres():
    b = make()
    assert b.euclid(cell(1, 2), cell(4, 6)) == 5.0
    assert b.euclid(cell(7, 0), cell(0, 1)) == pytest.approx(50**0.5)


def test_a_link_meeting_is_logged_with_each_partners_cell_and_the_tick_agreed():
    b = make(strategy="rendezvous", meeting="link", meeting_range=2.0)
    b.begin_tick(5)
    b._tick = 5
    b.strategy.request(b.robots[0], 5, Links({0: cell(0, 0), 1: cell(7, 7)}))
    r, p = b.robots
    assert r.meeting_cell != p.meeting_cell
    deadline = r.meeting_deadline
    assert b.meetings.log == [Meeting(0, 1, r.meeting_cell, p.meeting_cell, 5, deadline)]


def test_a_partner_plans_its_way_to_the_meeting_round_its_own_left_out_cells():
    b = make(strategy="rendezvous")
    p = b.robots[1]
    leave_out(p, [cell(x, 4) for x in range(1, W)])  # a row left out, open at the left
    b.strategy.request(b.robots[0], 5, Links({0: cell(7, 0), 1: cell(7, 7)}))
    assert p.mode is Mode.TO_MEETING and p.path
    assert not set(p.path) & set(p.avoid_until)


def test_declined_requests_are_counted_by_why_and_the_next_partner_is_asked():
    b = make(n=6, strategy="rendezvous", know=False)
    near = {1: cell(1, 0), 2: cell(2, 0), 3: cell(0, 7), 4: cell(1, 7), 5: cell(7, 3)}
    for r in b.robots:
        r.knowledge.known[:] = True
    b.robots[0].knowledge.safe[: 4 * W] = True  # the requester knows the top half
    for k in (1, 2, 5):
        b.robots[k].knowledge.safe[:] = True
    for k in (3, 4):  # these know only the bottom row: nowhere the requester offers
        b.robots[k].knowledge.safe[7 * W :] = True
    for k in (1, 2):  # busy: on their way to each other
        b.robots[k].mode, b.robots[k].partner = Mode.TO_MEETING, 3 - k
    b.strategy.request(b.robots[0], 5, Links({0: cell(0, 0), **near}))
    c = b.counters
    assert (c.requests, c.declined_busy, c.declined_unreachable) == (1, 2, 2)
    assert b.robots[0].partner == 5 and b.robots[5].partner == 0


@pytest.mark.parametrize(
    ("there", "path_r", "path_p"),
    [
        # three moves each: the partner stops one short of the shared cell
        (cell(6, 6), [cell(k, k) for k in range(1, 4)], [cell(5, 5), cell(4, 4)]),
        # one move for the requester: the partner, on the meeting cell's neighbour, waits
        (cell(2, 0), [cell(1, 0)], []),
        # the partner already stands on the meeting cell: the requester stops next to it
        (cell(1, 0), [], []),
    ],
)
def test_rovers_filling_a_cell_meet_on_neighbouring_cells(there, path_r, path_p):
    b = make(strategy="rendezvous", meeting_pair=True)
    b.strategy.request(b.robots[0], 5, Links({0: START, 1: there}))
    r, p = b.robots
    assert r.partner == 1 and list(r.path) == path_r and list(p.path) == path_p


def test_the_landing_site_is_offered_too_when_the_way_does_not_pass_it():
    b = make(strategy="rendezvous")
    r, p = b.robots
    column = [cell(0, y) for y in range(1, W)]
    r.knowledge.safe[column] = False  # the requester cannot drive the left column...
    p.knowledge.safe[:] = False  # ... the partner only that column and the landing site
    p.knowledge.safe[[START, *column]] = True
    b.strategy.request(r, 5, Links({0: cell(7, 7), 1: cell(0, 3)}))
    # its way towards the partner ends at (1, 2): the landing site is the one shared cell
    assert r.meeting_cell == START and p.meeting_cell == START
    assert list(p.path) == [cell(0, 2), cell(0, 1), START]


# ---------------------------------------------------------------------- exchanges
def test_the_papers_exchange_credits_each_end_with_what_it_alone_held_every_time():
    b = make(strategy="rendezvous", know=False)
    exchanged = Spy(b, "exchanged")
    r, p = b.robots
    for k, cells in ((0, [1, 2]), (1, [3])):
        b.sense(k, np.array(cells))
    r.knowledge.known[40] = True  # map knowledge without data travels too
    b.transfers.exchange(r, p)
    assert (r.delivered, p.delivered) == (2, 1)
    assert p.knowledge.known[40] and r.knowledge.known[3]
    b.sense(0, np.array([4]))
    b.sense(1, np.array([5, 6]))
    b.transfers.exchange(p, r)
    assert (r.delivered, p.delivered) == (3, 3)
    assert exchanged.calls == [(r, p, True), (p, r, True)]


def test_a_cut_short_exchange_from_the_base_still_carries_each_whole_cells_map():
    from tests.radio.test_timed_exchange import START as T_START
    from tests.radio.test_timed_exchange import Links as TimedLinks
    from tests.radio.test_timed_exchange import brain

    b = brain({9: 2, 10: 4}, strategy="base")  # robot 0 alone holds cells 9 and 10
    links = TimedLinks(rate=100.0)
    links.cells[0] = links.cells[1] = T_START
    b.robots[0].mode = Mode.TO_BASE
    b.begin_tick(1)
    b.communicate(1, links)  # robot 0 hands both to the base
    links.rate, links.up = 2.0, (lambda tick: tick <= 2)
    b.robots[1].mode = Mode.TO_BASE
    for tick in (2, 3):  # cell 9 whole, then the link drops
        links.tick = tick
        b.begin_tick(tick)
        b.communicate(tick, links)
    r1 = b.robots[1]
    assert b.counters.partial_exchanges == 1
    assert r1.knowledge.known[9] and r1.knowledge.safe[9] and not r1.knowledge.known[10]


# ---------------------------------------------------------------------- the base's wait
def test_a_robot_gives_up_on_a_silent_base_with_an_event_and_waits_afresh_next_time():
    b = make(strategy="base", base_wait=0, base_retry=5)
    r = b.robots[0]
    r.mode, r.path = Mode.TO_BASE, deque()
    silent = Links({0: START, 1: cell(5, 5)})
    b.begin_tick(0)
    b.strategy.travel(r, 0, silent)
    assert r.base_wait_until == 0 and r.mode is Mode.TO_BASE
    b.strategy.travel(r, 1, silent)
    assert r.mode is Mode.EXPLORE and r.base_wait_until == -1 and r.retry_at == 6
    given_up = events(b, EventKind.MEETING_ABORTED)
    assert [(e.robot, e.partner, e.cell) for e in given_up] == [(0, BASE, START)]
