"""``base``: every transfer goes to the fixed base station (the paper's first strategy).

On the threshold a robot drives back to the base station (the landing site, the map centre)
by the cheapest known route and exchanges both ways once the short link to it is up. At a
silent base (an outage, dropped links) it waits ``base_wait`` ticks, then explores again and
comes back ``base_retry`` ticks later (bounded: no livelock).
"""

from __future__ import annotations

from collections import deque

from marsbullet.brain.events import BASE, EventKind
from marsbullet.brain.exploration.body import LinkOracle
from marsbullet.brain.exploration.state import Mode, Order, RobotState
from marsbullet.brain.exploration.strategies.interface import Strategy


class BaseStation(Strategy):
    name = "base"
    orders = frozenset({Order.BASE})

    def threshold(self, r: RobotState, tick: int, links: LinkOracle) -> None:
        self.go_to_base(r, links, tick)

    def order(self, r: RobotState, order: Order, tick: int, links: LinkOracle) -> None:
        if order is Order.BASE:
            self.go_to_base(r, links, tick)

    def go_to_base(self, r: RobotState, links: LinkOracle, tick: int) -> None:
        brain = self.brain
        here = links.position(r.rid)
        route = brain.planner.route(here, brain.start, brain.safe(r, here))
        if route is None:  # cannot happen on a grid (it came from there); a blocked cell might
            r.retry_at = tick + brain.config.retry_interval
            return
        r.mode = Mode.TO_BASE
        r.path = deque(route[1:])

    def travel(self, r: RobotState, tick: int, links: LinkOracle) -> None:
        if r.mode is not Mode.TO_BASE:
            return
        if links.short_link(r.rid, BASE):
            self.brain.transfers.contact(r, None, links)
        elif not r.path:
            self._wait_for_base(r, tick)

    def _wait_for_base(self, r: RobotState, tick: int) -> None:
        """At the base, no exchange: wait ``base_wait`` ticks, then explore again and come back
        after ``base_retry`` ticks."""
        brain = self.brain
        if r.base_wait_until < 0:
            r.base_wait_until = tick + brain.config.base_wait
        elif tick >= r.base_wait_until:
            brain.event(EventKind.MEETING_ABORTED, r.rid, BASE, brain.start)
            r.mode = Mode.EXPLORE
            r.base_wait_until = -1
            r.retry_at = tick + brain.config.base_retry

    def goal(self, r: RobotState) -> int | None:
        return self.brain.start if r.mode is Mode.TO_BASE else None

    def no_route(self, r: RobotState) -> None:
        # the transfer is dropped and sought again at once, from wherever r then is
        r.mode = Mode.EXPLORE
        r.retry_at = 0
