"""``relay``: role-based relay exploration (after de Hoog, Cameron & Visser's role-based
exploration and MRESim's implementation of it).

Robots take one of two roles. The ``relays`` highest-numbered robots are **relays**: they do
not explore; each holds a post between the base station and the explorers it serves, and
ferries data from there to the base. The others are **explorers**: on the threshold an explorer
hands its data to its relay at the relay's post when that trip is shorter than the trip to the
base station (and the relay is free), else it goes to the base as in ``base``. A relay that
has received data drives it to the base, exchanges, and takes up its post again - re-chosen
each time from where its explorers are (known over the long-range link), so the post moves out
as the frontier recedes: the cell ``reach`` of the way along the relay's known route from the
base towards its explorers' centre. Data reaches the base through the relay.

Explorer ``e`` is served by relay ``relays[e % len(relays)]``; with one robot there are no
relays and the explorer uses the base. A meeting at a post has a deadline as a rendezvous
does (``meeting_slack`` x the longer trip + 20 ticks); a relay whose explorer does not come
gives up and returns to its post.
"""

from __future__ import annotations

from collections import deque

import numpy as np
from pydantic import Field

from marsbullet.brain.events import BASE, EventKind
from marsbullet.brain.exploration.body import LinkOracle
from marsbullet.brain.exploration.state import Mode, RobotState
from marsbullet.brain.exploration.strategies.base import BaseStation
from marsbullet.brain.exploration.strategies.interface import Strategy
from marsbullet.core.config import StrictModel

#: [ticks] how often an idle relay hears where its explorers are and moves its post
REPOST = 25


class RelayOptions(StrictModel):
    relays: int = Field(1, ge=1, le=9, description="robots serving as relays (at most robots - 1)")
    reach: float = Field(
        0.5, gt=0, le=1, description="a post's share of the way from the base to its explorers"
    )


class Relay(Strategy):
    name = "relay"
    Options = RelayOptions

    def __init__(self, brain, options=None) -> None:
        super().__init__(brain, options or RelayOptions())
        n = brain.n_robots
        k = min(self.options.relays, n - 1)
        self.relays = list(range(n - k, n))
        self._base = BaseStation(brain)
        self.post = {rid: brain.start for rid in self.relays}
        self.seen_at: dict[int, int] = {}  # explorer -> its last position a relay heard
        self._at: dict[int, int] = {}  # where each end of an exchange stood as it began
        for rid in self.relays:  # a relay never explores: it starts at its post, the base
            r = brain.robots[rid]
            r.mode, r.meeting_cell = Mode.TO_MEETING, brain.start

    def is_relay(self, k: int) -> bool:
        return k in self.post

    def relay_of(self, e: int) -> int | None:
        return self.relays[e % len(self.relays)] if self.relays else None

    # ---------------------------------------------------------------- explorers
    def threshold(self, r: RobotState, tick: int, links: LinkOracle) -> None:
        brain = self.brain
        k = self.relay_of(r.rid)
        relay = None if k is None else brain.robots[k]
        if relay is None or relay.partner is not None or relay.mode is not Mode.TO_MEETING:
            self._base.go_to_base(r, links, tick)
            return
        if not links.long_link(r.rid, relay.rid):  # cannot tell it where to wait
            self._base.go_to_base(r, links, tick)
            return
        here, post = links.position(r.rid), relay.meeting_cell
        safe = brain.safe(r, here)
        to_post = brain.planner.route(here, post, safe) if safe[post] else None
        to_base = brain.planner.route(here, brain.start, safe)
        if to_post is None or (to_base is not None and len(to_base) <= len(to_post)):
            self._base.go_to_base(r, links, tick)
            return
        if brain.config.meeting_pair and len(to_post) > 1:  # a rover fills a cell
            to_post = to_post[:-1]
        there = links.position(relay.rid)
        route_relay = [there, *relay.path]
        slack = brain.config.meeting_slack
        deadline = tick + int(slack * max(len(to_post), len(route_relay))) + 20
        brain.meetings.agree(r, relay, (to_post[-1], post), (to_post, route_relay), deadline)
        brain.event(EventKind.MEETING_AGREED, r.rid, relay.rid, to_post[-1], post)

    # ---------------------------------------------------------------- every trip
    def travel(self, r: RobotState, tick: int, links: LinkOracle) -> None:
        brain = self.brain
        if r.mode is Mode.TO_BASE:
            if self.is_relay(r.rid):
                if links.short_link(r.rid, BASE):
                    self._contact(r, None, links)
                return
            self._base.travel(r, tick, links)
            return
        if r.partner is None:  # a relay at (or driving to) its post, nobody coming
            if self.is_relay(r.rid):
                self._idle(r, tick, links)
            return
        p = brain.robots[r.partner]
        if p.mode is not Mode.LOST and links.short_link(r.rid, p.rid):
            self._contact(r, p, links)
        elif tick > r.meeting_deadline:
            brain.meetings.abort(r, p, tick)
            for robot in (r, p):
                if self.is_relay(robot.rid) and robot.mode is not Mode.LOST:
                    self._to_post(robot, links.position(robot.rid))

    def _contact(self, r: RobotState, p: RobotState | None, links: LinkOracle) -> None:
        for robot in (r, p):
            if robot is not None:
                self._at[robot.rid] = links.position(robot.rid)
        self.brain.transfers.contact(r, p, links)

    def _idle(self, r: RobotState, tick: int, links: LinkOracle) -> None:
        """A relay with nobody coming: every ``REPOST`` ticks it hears where its explorers
        are and moves its post out with them; at the base it first takes the base's map (an
        exchange), so it can plan over the cells the team has reported."""
        if r.path or tick < r.retry_at:
            return
        r.retry_at = tick + REPOST
        for e in range(self.brain.n_robots):
            if self.relay_of(e) == r.rid and not self.is_relay(e):
                if not self.brain.is_lost(e) and links.long_link(r.rid, e):
                    self.seen_at[e] = links.position(e)
        here = links.position(r.rid)
        if here == self.brain.start and links.short_link(r.rid, BASE):
            self._contact(r, None, links)  # then :meth:`exchanged` sends it to its post
        elif self._choose_post(r, here) != r.meeting_cell:
            self._to_post(r, here)

    def exchanged(self, r: RobotState, p: RobotState | None, complete: bool) -> None:
        brain = self.brain
        for robot, other in ((r, p), (p, r)):
            if robot is None or not self.is_relay(robot.rid) or robot.mode is Mode.LOST:
                continue
            here = self._at.get(robot.rid, brain.start)
            if other is None:  # delivered at the base: back out to its post
                self._to_post(robot, here)
                continue
            route = brain.planner.route(here, brain.start, brain.safe(robot, here))
            if route is None:
                self._to_post(robot, here)
                continue
            robot.mode, robot.path = Mode.TO_BASE, deque(route[1:])

    def _to_post(self, r: RobotState, here: int) -> None:
        brain = self.brain
        post = self._choose_post(r, here)
        route = brain.planner.route(here, post, brain.safe(r, here)) or [here]
        r.mode, r.partner = Mode.TO_MEETING, None
        r.meeting_cell, r.path = route[-1], deque(route[1:])
        self.post[r.rid] = route[-1]

    def _choose_post(self, r: RobotState, here: int) -> int:
        brain = self.brain
        cells = [c for e, c in sorted(self.seen_at.items()) if self.relay_of(e) == r.rid]
        if not cells:
            return self.post[r.rid]
        w = brain.shape[1]
        cx = float(np.mean([c % w for c in cells]))
        cy = float(np.mean([c // w for c in cells]))
        safe = brain.safe(r, here)
        known = np.flatnonzero(safe)
        d2 = (known % w - cx) ** 2 + (known // w - cy) ** 2
        toward = int(known[np.argmin(d2)])
        route = brain.planner.route(brain.start, toward, safe)
        if not route:
            return self.post[r.rid]
        return route[int(self.options.reach * (len(route) - 1))]

    def goal(self, r: RobotState) -> int | None:
        if r.mode is Mode.TO_BASE:
            return self.brain.start
        return r.meeting_cell if r.mode is Mode.TO_MEETING else None

    def no_route(self, r: RobotState) -> None:
        if r.mode is Mode.TO_BASE and not self.is_relay(r.rid):
            self._base.no_route(r)
