"""``rendezvous``: pairwise intermittent rendezvous (the paper's second strategy).

On the threshold a robot requests a partner over the long-range link (nearest first); the
first to accept agrees a meeting, both drive there and exchange once the short link is up, or
give up at the meeting's deadline. Messages are small: positions, a list of candidate meeting
cells, accept/decline. Meeting points follow the run's ``meeting`` rule (docs/radio.md).
"""

from __future__ import annotations

import math
from collections.abc import Callable

import numpy as np

from marsbullet.brain.events import EventKind
from marsbullet.brain.exploration.body import LinkOracle
from marsbullet.brain.exploration.state import Mode, Order, RobotState
from marsbullet.brain.exploration.strategies.interface import Strategy

Agreement = tuple[int, int, list[int], list[int]]  # (requester's cell, partner's, routes)


class Rendezvous(Strategy):
    name = "rendezvous"
    meetings = True
    orders = frozenset({Order.MEETING})

    def __init__(self, brain, options=None) -> None:
        super().__init__(brain, options)
        config = brain.config
        # offsets beyond the map's size never join two of its cells: a huge range costs no
        # more than the whole map
        reach = min(config.meeting_range, float(sum(brain.shape)))  # past any two map cells
        r = min(math.floor(reach), max(brain.shape) - 1)
        self._meeting_window = sorted(
            (dx * dx + dy * dy, dy, dx)
            for dy in range(-r, r + 1)
            for dx in range(-r, r + 1)
            if dx * dx + dy * dy <= reach**2 + 1e-9
        )
        # meeting = "link": does the body's radio model predict the data link up between
        # robots on these two cells? (None: range only)
        self.meeting_link: Callable[[int, int], bool] = brain.meeting_link or self._in_range

    def threshold(self, r: RobotState, tick: int, links: LinkOracle) -> None:
        self.request(r, tick, links)

    def order(self, r: RobotState, order: Order, tick: int, links: LinkOracle) -> None:
        if order is Order.MEETING:
            self.request(r, tick, links)

    def goal(self, r: RobotState) -> int | None:
        return r.meeting_cell if r.mode is Mode.TO_MEETING else None

    def travel(self, r: RobotState, tick: int, links: LinkOracle) -> None:
        if r.mode is not Mode.TO_MEETING or r.partner is None:
            return
        brain = self.brain
        p = brain.robots[r.partner]
        # A lost partner's radio is dead; the robot cannot tell it from one that is late, so
        # it waits for the meeting's deadline like for any partner that does not come.
        if p.mode is not Mode.LOST and links.short_link(r.rid, p.rid):
            brain.transfers.contact(r, p, links)
        elif tick > r.meeting_deadline:
            brain.meetings.abort(r, p, tick)
        elif brain.config.meeting == "link" and r.rid < p.rid:
            self._close_in(r, p, links)

    def request(self, r: RobotState, tick: int, links: LinkOracle) -> None:
        """Ask partners (nearest first) over the long-range link; first acceptance wins.

        A partner declines when already committed to a transfer ("busy") or when no candidate
        is reachable on its own known safe cells ("unreachable"). With every partner declining,
        the requester keeps exploring and asks again after ``retry_interval`` ticks."""
        brain = self.brain
        brain.counters.requests += 1
        brain.event(EventKind.REQUEST, r.rid)
        here = links.position(r.rid)
        # a lost robot's radio is dead: it never answers
        peers = [
            p
            for p in brain.robots
            if p.rid != r.rid and p.mode is not Mode.LOST and links.long_link(r.rid, p.rid)
        ]
        peers.sort(key=lambda p: (brain.euclid(here, links.position(p.rid)), p.rid))
        for p in peers:
            if p.mode is not Mode.EXPLORE:
                brain.counters.declined_busy += 1
                continue
            agreed = self.agree_meeting(r, p, here, links.position(p.rid))
            if agreed is None:
                brain.counters.declined_unreachable += 1
                continue
            cell, cell_p, route_r, route_p = agreed
            slack = brain.config.meeting_slack
            deadline = tick + int(slack * max(len(route_r), len(route_p))) + 20
            brain.meetings.agree(r, p, (cell, cell_p), (route_r, route_p), deadline)
            # a link meeting's event carries the partner's own cell of the pair
            value = cell_p if brain.config.meeting == "link" else None
            brain.event(EventKind.MEETING_AGREED, r.rid, p.rid, cell, value)
            return
        r.retry_at = tick + brain.config.retry_interval

    def agree_meeting(
        self, r: RobotState, p: RobotState, here: int, there: int
    ) -> Agreement | None:
        """(requester's cell, partner's cell, their routes): the meeting minimising the later
        arrival, reachable by both on their own known cells.

        Requester: candidates = cells of its cheapest known route towards the partner's reported
        position (its known safe cell nearest to it), plus the landing site, which every robot
        knows. Partner: the candidate with the least max(its cost, requester's cost) (``paper``:
        both go there), or with ``meeting = link`` the candidate and a cell of its own within
        the meeting range, with the data link predicted up between them (:meth:`_link_meeting`).
        """
        brain = self.brain
        planner, cfg = brain.planner, brain.config
        safe_r = brain.safe(r, here)
        known_cells = np.flatnonzero(safe_r)
        w = brain.shape[1]
        d2 = (known_cells % w - there % w) ** 2 + (known_cells // w - there // w) ** 2
        toward = int(known_cells[np.argmin(d2)])
        route = planner.route(here, toward, safe_r) or [here]
        step = max(1, math.ceil(len(route) / cfg.max_candidates))
        candidates = {c: i for i, c in enumerate(route) if i % step == 0 or i == len(route) - 1}
        routes = {c: route[: i + 1] for c, i in candidates.items()}
        if brain.start not in candidates:
            back = planner.route(here, brain.start, safe_r)
            if back is not None:
                candidates[brain.start] = len(back) - 1
                routes[brain.start] = back
        safe_p = brain.safe(p, there)
        if cfg.meeting == "link":
            return self._link_meeting(candidates, routes, there, safe_p)
        cell = planner.best_meeting(there, safe_p, candidates)
        if cell is None:
            return None
        route_p = planner.route(there, cell, safe_p)
        if route_p is None:
            return None
        route_r = routes[cell]
        if cfg.meeting_pair:  # one of the two stops next to the meeting cell
            if len(route_p) > 1:
                route_p = route_p[:-1]
            elif len(route_r) > 1:
                route_r = route_r[:-1]
        return cell, cell, route_r, route_p

    def _link_meeting(
        self, offers: dict[int, int], routes: dict[int, list[int]], there: int, safe_p: np.ndarray
    ) -> Agreement | None:
        """The pair (offered cell a, partner's cell b) minimising (max, sum) of the two
        arrivals (moves), b reachable on the partner's known safe cells, within the meeting
        range of a, and the data link predicted up between them; b != a where robots fill a
        cell (``meeting_pair``). None: no such pair."""
        brain = self.brain
        pair = brain.config.meeting_pair
        dist = brain.planner.moves_from(there, safe_p)
        h, w = brain.shape
        best: tuple[int, int, int, int] | None = None
        for a, cost_a in sorted(offers.items(), key=lambda kv: (kv[1], kv[0])):
            if best is not None and cost_a > best[0]:  # offers come cheapest first
                break
            ax, ay = a % w, a // w
            near = []
            for _, dy, dx in self._meeting_window:
                x, y = ax + dx, ay + dy
                if 0 <= x < w and 0 <= y < h and dist[y * w + x] >= 0:
                    near.append((int(dist[y * w + x]), y * w + x))
            near.sort()
            for d, b in near:  # nearest first: the first pair with a link is a's best
                if pair and b == a:
                    continue
                if best is not None and (max(cost_a, d), cost_a + d) >= best[:2]:
                    break
                if self.meeting_link(a, b):
                    best = (max(cost_a, d), cost_a + d, a, b)
                    break
        if best is None:
            return None
        _, _, a, b = best
        route_p = brain.planner.route(there, b, safe_p)
        if route_p is None:
            return None
        return a, b, routes[a], route_p

    def _close_in(self, r: RobotState, p: RobotState, links: LinkOracle) -> None:
        """Both partners of a link meeting stand on their cells and the link the plan
        predicted is not up (a body's radio sees more than the plan's cell centres: the
        physics body's rovers stand off-centre, tilted): the lower id drives on towards the
        other, stopping next to it where robots fill a cell - the paper's meeting."""
        if r.path or p.path or p.mode is not Mode.TO_MEETING:
            return
        brain = self.brain
        here, there = links.position(r.rid), links.position(p.rid)
        if brain.euclid(here, there) < 1.5:  # already next to it: wait for the deadline
            return
        route = brain.planner.route_into(here, there, brain.safe(r, here))
        if route is None:
            return
        if brain.config.meeting_pair:
            route = route[:-1]
        r.meeting_cell = route[-1]
        r.path.extend(route[1:])

    def _in_range(self, a: int, b: int) -> bool:
        return self.brain.euclid(a, b) <= self.brain.config.meeting_range + 1e-9
