"""The exploration brain: per-robot state machines and the two transfer strategies.

Written once over grid cells; a body moves the robots. The call order between brain and body
is :class:`marsbullet.episode.exploration.ExplorationEpisode`; the body protocol is
:class:`marsbullet.brain.exploration.body.ExplorationBody`. Nothing outside the brain reads its
fields: bodies, missions and hooks use the query methods (:meth:`ExplorationBrain.is_lost`,
:meth:`~ExplorationBrain.stats`, :meth:`~ExplorationBrain.robot_view`, ...) and the events the
brain reports (:mod:`marsbullet.brain.events`).

Strategies (``connection_time`` = threshold on new data since the last transfer):

* ``base``: on the threshold a robot drives back to the base station (map centre) by the
  cheapest known route and exchanges both ways once within short range.
* ``rendezvous``: on the threshold a robot requests a partner over the long-range link. The
  protocol is in :meth:`ExplorationBrain._request_rendezvous` and docs/exploration.md.
* ``none``: never transfer (pure exploration, for reference).
"""

from __future__ import annotations

import math
from collections import deque
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from enum import Enum
from typing import Any, Literal

import numpy as np

from marsbullet.brain.events import BASE, Event, EventKind
from marsbullet.brain.exploration.body import LinkOracle
from marsbullet.brain.exploration.frontier import FrontierPolicy, plan_to_frontier
from marsbullet.brain.exploration.knowledge import DataLedger, MapKnowledge, units
from marsbullet.brain.kernels import Backend, load
from marsbullet.brain.planner import Planner

Strategy = Literal["base", "rendezvous", "none"]
# Who picks an exploring robot's next trip: the brain itself (every run command), or a policy
# that orders it (the learning environments, marsbullet.envs) — the protocol stays the brain's.
Goals = Literal["brain", "policy"]
__all__ = [
    "BASE",
    "ExplorationBrain",
    "ExplorationConfig",
    "Goals",
    "LinkOracle",
    "Mode",
    "Order",
    "RobotView",
]


class Mode(Enum):
    EXPLORE = "explore"
    TO_BASE = "to_base"
    TO_MEETING = "to_meeting"
    EXCHANGING = "exchanging"  # a timed exchange is under way (it stays put until it ends)
    LOST = "lost"  # tipped over or otherwise out of the mission (physics body)
    STRANDED = "stranded"  # cannot drive out of where it stands: parked, keeps its data


@dataclass(frozen=True)
class ExplorationConfig:
    """Brain settings (cells and ticks). Defaults are the documented reproduction settings."""

    strategy: Strategy = "rendezvous"
    connection_time: float = 400.0
    frontier: FrontierPolicy = "nearest"
    # Re-plan when the target frontier cell becomes known before arrival (the literal reading),
    # or finish the planned trip first ("trip").
    replan: Literal["on_known", "trip"] = "on_known"
    retry_interval: int = 10  # ticks before a declined requester asks again
    meeting_slack: float = 2.0  # abort a rendezvous after slack * planned travel + 20 ticks
    max_candidates: int = 32  # meeting-point candidates per request (small message)
    # A run stops as stalled at once when every robot is lost or stranded; and, as a safety net
    # that a working body never reaches, after this many ticks in which no robot entered a cell
    # and no exchange happened.
    stall_ticks: int = 100
    # Base outage: a robot that has arrived at the base and got no exchange for ``base_wait``
    # ticks explores again and drives back ``base_retry`` ticks later (docs/faults.md).
    base_wait: int = 20
    base_retry: int = 50
    # A cell a robot could not drive into (``blocked``) is left out of its plans for
    # ``block_cooldown`` x 2^(failures - 1) ticks, then retried; after ``block_retries``
    # failures the robot gives it up (docs/exploration.md, "Blocked cells").
    block_cooldown: int = 10
    block_retries: int = 3
    # Give-way deadlock: after ``yield_limit`` yields with no cell entered, a rover takes the
    # other way round: the next cell is left out of its plans for ``block_cooldown`` ticks
    # (not a failure: nothing is learnt about the terrain) and it re-plans.
    yield_limit: int = 30
    # Rendezvous: the partner's route stops one cell short of the meeting cell, so two rovers
    # never drive onto one cell (a body where robots fill a cell: physics). The grid keeps the
    # paper's single meeting cell.
    meeting_pair: bool = False
    # Meeting points (docs/radio.md "Meeting points"): "paper" - the partners drive
    # to one cell (the partner picks, of the requester's offers, the one both reach soonest);
    # "link" - each partner to its own cell of a pair at most ``meeting_range`` cells apart
    # where the planned data link is predicted up (the brain's ``meeting_link``), the pair
    # minimising the later arrival: they stop where the link will work.
    meeting: Literal["paper", "link"] = "paper"
    meeting_range: float = 2.0
    # "policy": an exploring robot with no plan waits for an order (:meth:`ExplorationBrain.order`)
    # instead of planning a trip itself.
    goals: Goals = "brain"
    # Timed exchanges (a link with a throughput, docs/radio.md): an exchange moves data at the short
    # link's rate (``LinkOracle.short_rate``, bytes/s) and lasts until everything has moved or
    # the link drops; ``tick_seconds`` is a tick's duration and ``unit_bytes`` the size of a
    # data unit. False: the paper's instantaneous exchange.
    timed_exchanges: bool = False
    tick_seconds: float = 1.0
    unit_bytes: float = 1.0


class Order(Enum):
    """What a policy can ask of an exploring robot; carried out at the start of the next tick."""

    NEAREST = "nearest"  # a trip to the nearest frontier cell (ties: the robot's own stream)
    GOAL = "goal"  # a trip to a given frontier cell
    OWN = "own"  # a trip of the brain's own choosing (its frontier policy), if it has none
    BASE = "base"  # drive to the base station for a transfer (base strategy)
    MEETING = "meeting"  # request a rendezvous now (rendezvous strategy)


@dataclass(frozen=True)
class RobotView:
    """A read-only snapshot of one robot's brain state, for hooks (traces, faults)."""

    mode: str
    target: int  # the cell the robot is heading for (-1: none)
    known_cells: int
    partner: int | None
    new_data: int  # data gained since the last transfer


@dataclass
class RobotState:
    rid: int
    knowledge: MapKnowledge
    rng: np.random.Generator
    mode: Mode = Mode.EXPLORE
    path: deque = field(default_factory=deque)
    target: int = -1
    new_data: int = 0  # data gained since the last transfer (compared with connection_time)
    moves: int = 0
    transfer_moves: int = 0  # moves made driving to a transfer (base or meeting point)
    trips: int = 0  # exploration plans started
    partner: int | None = None
    meeting_cell: int = -1
    meeting_deadline: int = 0
    retry_at: int = 0
    lost_unique_data: int = 0  # data only this robot held when it was lost
    cells_lost: int = 0  # accessible cells only it had seen, to be seen again
    base_wait_until: int = -1  # arrived at a silent base: give up at this tick (-1: not waiting)
    # Blocked cells: failures so far, and the tick until which each is left out of plans
    # (a cell given up stays out for good: ``math.inf``).
    failures: dict[int, int] = field(default_factory=dict)
    avoid_until: dict[int, float] = field(default_factory=dict)
    avoid: np.ndarray | None = None  # mask of the cells left out now (None: none ever)
    yields: int = 0  # yields since the robot last entered a cell
    no_plan: bool = False  # its last look for a frontier found none it can reach
    cells_found: int = 0  # accessible cells it was the first of the team to see
    delivered: int = 0  # data only it held, handed over in exchanges


@dataclass
class Transfer:
    """A timed exchange under way between robot ``a`` and ``b`` (None: the base)."""

    a: int
    b: int | None
    queue: deque  # (cell, receiver mask) still to move, in sending order
    units: float = 0.0  # data units moved so far
    ticks: float = 0.0  # link time used so far [ticks]
    sent: dict[int, float] = field(default_factory=dict)  # units each end sent (BASE: base)


@dataclass
class Counters:
    exchanges: int = 0
    partial_exchanges: int = 0  # timed exchanges cut short by a dropped link or a lost robot
    units_moved: float = 0.0  # data units moved by timed exchanges (partial cells included)
    exchange_ticks: float = 0.0  # link time timed exchanges took [ticks]
    requests: int = 0
    declined_busy: int = 0
    declined_unreachable: int = 0
    aborted: int = 0
    blocked: int = 0
    yielded: int = 0


class ExplorationBrain:
    """Decision logic for ``n_robots`` robots on a map with true passability ``passable``.

    ``kernels`` picks the planner's kernel backend (:mod:`marsbullet.brain.kernels`); both give
    the same decisions, they differ in speed and in whether the process loads numba."""

    def __init__(
        self,
        passable: np.ndarray,
        step_cost: np.ndarray,
        n_robots: int,
        start: int,
        config: ExplorationConfig,
        cell_values: np.ndarray,
        rngs: list[np.random.Generator],
        accessible: np.ndarray | None = None,
        kernels: Backend = "numba",
        keep_out: np.ndarray | None = None,
        meeting_link: Callable[[int, int], bool] | None = None,
    ) -> None:
        self.shape = passable.shape
        # meeting = "link": does the body's radio model predict the data link up between
        # robots on these two cells? (None: range only)
        self._meeting_link = meeting_link or self._in_meeting_range
        # offsets beyond the map's size never join two of its cells: a huge range costs no more
        # than the whole map
        reach = min(config.meeting_range, float(sum(self.shape)))  # past any two map cells
        r = min(math.floor(reach), max(self.shape) - 1)
        self._meeting_window = sorted(
            (dx * dx + dy * dy, dy, dx)
            for dy in range(-r, r + 1)
            for dx in range(-r, r + 1)
            if dx * dx + dy * dy <= reach**2 + 1e-9
        )
        # keep_out: cells the body's traversability map forbids (the physics body; the grid
        # drives every passable cell). The robots learn them as obstacles when they see them;
        # the accessible cells they cut off are counted apart, not towards completion.
        self.keep_out = None if keep_out is None else keep_out.reshape(-1).astype(bool)
        self.passable = passable.reshape(-1)
        if self.keep_out is not None:
            self.passable = self.passable & ~self.keep_out
        self.planner = Planner(passable.shape, step_cost.reshape(-1), kernels)
        self._kernels = load(kernels)
        self._observe = self._kernels.observe
        self.config = config
        self.start = start
        n = self.passable.size
        self.robots = [RobotState(k, MapKnowledge(n), rngs[k]) for k in range(n_robots)]
        self.base = MapKnowledge(n)  # the base station's map (base strategy)
        self.ledger = DataLedger(cell_values, n_robots, kernels)
        self.team_seen = np.zeros(n, dtype=bool)
        self.counters = Counters()
        # Cells that count for completion (reachable from the start); default: every cell.
        self.accessible = np.ones(n, dtype=bool) if accessible is None else accessible.reshape(-1)
        self.accessible_total = int(self.accessible.sum())
        self.accessible_seen = 0
        # Cells the team gave up (blocked after retries) and the accessible cells that are
        # unreachable from the start without them: they do not count towards completion.
        self.given_up = np.zeros(n, dtype=bool)
        self.unreachable = np.zeros(n, dtype=bool)
        self._n_given_up = 0
        self._kept_out = np.zeros(n, dtype=bool)  # accessible cells cut off by keep-out
        if self.keep_out is not None:
            reach = self.planner.reachable(start, self.passable)
            self._kept_out = self.accessible & ~reach
            self.unreachable = self._kept_out.copy()
        self._excludes = bool(self._kept_out.any())  # completion ignores some cells from now
        self._last_progress = 0  # tick of the last cell entered or exchange made
        self._tick = 0
        self.events: list[Event] = []  # drained by the episode loop every tick
        self._now = 0  # the tick being run (event time stamps)
        self._active = list(range(n_robots))
        self.lost_order: list[int] = []  # robots lost, in order
        self.stranded: list[int] = []  # robots found stranded, in order
        self._to_halt: list[int] = []  # robots the brain took out, for the body to stop
        self.moves_at_first_loss: int | None = None  # team moves when the first robot was lost
        self._plans_trips = config.goals == "brain"
        self._orders: dict[int, tuple[Order, int]] = {}  # a policy's, for the next tick
        self._transfers: dict[int, Transfer] = {}  # timed exchanges under way, by robot a

    # ------------------------------------------------------------------ queries

    @property
    def n_robots(self) -> int:
        return len(self.robots)

    def is_lost(self, k: int) -> bool:
        return self.robots[k].mode is Mode.LOST

    def active_robots(self) -> list[int]:
        """Robots still in the mission (a list kept up to date by :meth:`lost`; do not edit)."""
        return self._active

    def mode(self, k: int) -> Mode:
        return self.robots[k].mode

    def robot_view(self, k: int) -> RobotView:
        r = self.robots[k]
        return RobotView(
            r.mode.value, r.target, int(r.knowledge.known.sum()), r.partner, r.new_data
        )

    def known_mask(self, k: int) -> np.ndarray:
        """(cells,) read-only view of the cells robot ``k`` knows (for traces)."""
        view = self.robots[k].knowledge.known.view()
        view.flags.writeable = False
        return view

    def stats(self) -> dict[str, Any]:
        """Counters of the protocol so far (exchanges, requests, ..., blocked)."""
        c = self.counters
        return {
            "exchanges": c.exchanges,
            "requests": c.requests,
            "declined_busy": c.declined_busy,
            "declined_unreachable": c.declined_unreachable,
            "aborted_meetings": c.aborted,
            "blocked_events": c.blocked,
            "yielded_events": c.yielded,
        }

    def lost_unique_data(self) -> int:
        """Data units that were held only by robots when they were lost."""
        return sum(r.lost_unique_data for r in self.robots)

    def transfer_stats(self) -> dict[str, Any]:
        """Timed exchanges: completed, cut short, data moved (units and bytes) and link time."""
        c, cfg = self.counters, self.config
        return {
            "exchanges": c.exchanges,
            "partial_exchanges": c.partial_exchanges,
            "units_moved": round(c.units_moved, 6),
            "bytes_moved": round(c.units_moved * cfg.unit_bytes, 3),
            "exchange_seconds": round(c.exchange_ticks * cfg.tick_seconds, 6),
        }

    def loss_stats(self) -> dict[str, Any]:
        """What losses cost: robots lost (in order), data only they held, accessible cells only
        they had seen (seen again before the run could complete), team moves since the first."""
        moves = sum(r.moves for r in self.robots)
        first = self.moves_at_first_loss
        return {
            "lost_robots": list(self.lost_order),
            "lost_unique_data": self.lost_unique_data(),
            "cells_lost": sum(r.cells_lost for r in self.robots),
            "extra_moves_after_loss": 0 if first is None else moves - first,
            "stranded_robots": list(self.stranded),
        }

    def stall_reason(self) -> str:
        """Why the mission cannot go on ("" while it can)."""
        if self.done:
            return ""
        if not self.active_robots():
            if not self.stranded:
                return "every robot lost"
            return "every robot stranded" if not self.lost_order else "every robot lost or stranded"
        if self._tick - self._last_progress > self.config.stall_ticks:
            return f"no robot moved or exchanged for {self.config.stall_ticks} ticks"
        return ""

    def begin_tick(self, tick: int) -> None:
        """Tick ``tick`` (1-based) starts: stamps the events the body's reports cause."""
        self._now = tick

    def drain_events(self) -> list[Event]:
        events = self.events
        if events:  # most ticks have none: keep the per-tick cost at one truth test
            self.events = []
        return events

    def _event(self, kind: EventKind, robot: int, partner=None, cell=None, value=None) -> None:
        self.events.append(Event(self._now, kind, robot, partner, cell, value))

    @property
    def done(self) -> bool:
        """Every accessible cell the robots can still reach has been seen by some robot."""
        if self.accessible_seen >= self.accessible_total:
            return True
        if not (self._n_given_up or self._excludes):  # the grid body: nothing given up
            return False
        left = int(np.count_nonzero(self.unreachable & ~self.team_seen))
        return self.accessible_seen + left >= self.accessible_total

    @property
    def stalled(self) -> bool:
        """The mission cannot go on: every robot is lost or stranded, or (a safety net) no robot
        has entered a cell or exchanged data for ``stall_ticks`` ticks."""
        if not self._active:
            return True
        return self._tick - self._last_progress > self.config.stall_ticks

    def unreachable_cells(self) -> dict[str, int]:
        """Accessible cells left out of completion: given up after repeated blocked reports,
        and those behind them (unreachable from the start without the given-up cells)."""
        kept = self._kept_out
        gave_up = int(np.count_nonzero(self.given_up & self.accessible & ~kept))
        total = int(np.count_nonzero(self.unreachable & ~kept))
        out = {"blocked_after_retries": gave_up, "behind_blocked": total - gave_up}
        if self.keep_out is not None:  # the physics body's traversability map
            keep = int(np.count_nonzero(self.keep_out & self.accessible))
            out["keep_out"] = keep
            out["behind_keep_out"] = int(np.count_nonzero(kept)) - keep
        return out

    # ------------------------------------------------------------------ body interface

    def path(self, k: int, position: int) -> deque:
        """Cells robot k should drive next (plans a new exploration trip if it has none, unless
        a policy orders its trips)."""
        r = self.robots[k]
        if not r.path and r.mode is Mode.EXPLORE and self._plans_trips:
            self._plan_trip(r, position, self.config.frontier)
        return r.path

    def _plan_trip(self, r: RobotState, position: int, policy: FrontierPolicy) -> None:
        known, safe = r.knowledge.known, self._safe(r, position)
        if r.avoid is not None:  # a left-out unknown cell is no target either
            known = known | r.avoid
        plan = plan_to_frontier(self.planner, position, known, safe, policy, r.rng)
        self._start_trip(r, plan)

    def _start_trip(self, r: RobotState, plan: list[int] | None) -> None:
        r.no_plan = not plan
        if plan:
            r.path.extend(plan)
            r.target = plan[-1]
            r.trips += 1

    # ------------------------------------------------------------------ a policy's orders

    def order(self, k: int, order: Order, cell: int = -1) -> None:
        """Robot k is to carry out ``order`` at the start of the next tick (``cell``: the
        frontier cell of :attr:`Order.GOAL`). Only an exploring robot takes orders; the
        protocol (thresholds, partners declining, exchanges) stays the brain's."""
        if self.robots[k].mode is not Mode.EXPLORE:
            raise ValueError(f"robot {k} is in mode {self.robots[k].mode.value}, not exploring")
        self._orders[k] = (order, cell)

    @property
    def has_orders(self) -> bool:
        return bool(self._orders)

    def carry_out_orders(self, links: LinkOracle) -> None:
        """The orders given since the last tick, robot by robot (called as a tick begins)."""
        orders, self._orders = self._orders, {}
        tick = self._now
        for k, (order, cell) in sorted(orders.items()):
            r = self.robots[k]
            if r.mode is not Mode.EXPLORE:
                continue
            here = links.position(k)
            if order is Order.BASE:
                self._go_to_base(r, links, tick)
            elif order is Order.MEETING:
                self._request_rendezvous(r, tick, links)
            elif order is Order.OWN:
                if not r.path:
                    self._plan_trip(r, here, self.config.frontier)
            else:
                r.path.clear()
                if order is Order.NEAREST:
                    self._plan_trip(r, here, "nearest")
                else:
                    route = self.planner.route_into(here, cell, self._safe(r, here))
                    self._start_trip(r, None if route is None else route[1:] or None)

    def frontier_targets(
        self, k: int, position: int, n: int, spread: int, reach: int
    ) -> np.ndarray:
        """(<= n, 2) frontier cells robot k can reach over its known safe cells and their
        moves from ``position``, nearest first, each at least ``spread`` cells (Chebyshev) from
        those before it, within ``reach`` moves more than the nearest."""
        r = self.robots[k]
        known = r.knowledge.known if r.avoid is None else r.knowledge.known | r.avoid
        return self.planner.spread_targets(
            position, self._safe(r, position), ~known, n, spread, reach
        )

    def counters_of(self, k: int) -> tuple[int, int, int]:
        """Robot k's moves, accessible cells it was first to see, unique data it handed over."""
        r = self.robots[k]
        return r.moves, r.cells_found, r.delivered

    def can_request(self, k: int) -> bool:
        """Whether robot k may request a rendezvous now (exploring, not waiting to retry)."""
        r = self.robots[k]
        return r.mode is Mode.EXPLORE and self._tick + 1 >= r.retry_at  # the next tick

    def has_plan(self, k: int) -> bool:
        return bool(self.robots[k].path)

    def plan_length(self, k: int) -> int:
        return len(self.robots[k].path)

    def new_data(self, k: int) -> int:
        """Data robot k gained since its last transfer (compared with ``connection_time``)."""
        return self.robots[k].new_data

    def local_view(self, k: int, x: int, y: int, r: int, out: np.ndarray) -> None:
        """Robot k's map about (x, y) into ``out`` (4, 2r+1, 2r+1): channel 0 the cells it
        knows, 1 the impassable ones it knows, 3 the data it holds (cell value / 4); channel 2
        is left to the caller. Outside the map counts as a known wall."""
        kn, led = self.robots[k].knowledge, self.ledger
        h, w = self.shape
        self._kernels.local_view(
            kn.known, kn.safe, led.holders, led.values, led.bit(k), w, h, x, y, r, out
        )

    def unique_data(self) -> np.ndarray:
        """(robots,) data each robot alone holds (at risk should it be lost)."""
        return self.ledger.unique_per_robot()

    def entered(self, k: int, cell: int, sensed: np.ndarray) -> None:
        """Robot k moved into ``cell`` and sees ``sensed`` (flat indices) from there."""
        r = self.robots[k]
        path = r.path
        if path and path[0] == cell:  # the usual case: no scan of the whole path
            path.popleft()
        elif cell in path:
            # a body that cuts corners (physics) may skip planned cells
            while path.popleft() != cell:
                pass
        r.moves += 1
        r.yields = 0
        self._last_progress = self._tick
        if r.mode is not Mode.EXPLORE:
            r.transfer_moves += 1
        self.sense(k, sensed)
        # Re-plan when the next step turns out unsafe, or (literal reading) the target is known.
        if r.mode is Mode.EXPLORE and r.path:
            blocked = not self.passable[r.path[0]] and r.knowledge.known[r.path[0]]
            if blocked or (self.config.replan == "on_known" and r.knowledge.known[r.target]):
                r.path.clear()

    def blocked(self, k: int, position: int) -> None:
        """Robot k could not drive into the next cell of its path (a body that can get stuck).

        Not a permanent fact: the cell is left out of k's plans for a cooldown that doubles with
        each failure, then retried (from wherever k is then); after ``block_retries`` failures k
        gives it up, and the team stops counting it (and what lies behind it) for completion.
        k re-plans: a new exploration trip, or a new route to the transfer it is driving to;
        with no route left the transfer is dropped and retried later."""
        r = self.robots[k]
        self.counters.blocked += 1
        self._event(EventKind.BLOCKED, k, cell=int(r.path[0]) if r.path else int(position))
        if r.path:
            cell = int(r.path[0])
            if cell not in (self.start, r.meeting_cell, position):
                self._avoid(r, cell)
        self._replan(r, position)

    def _replan(self, r: RobotState, position: int) -> None:
        """Drop r's path: a new exploration trip follows, or a new route to its transfer (with
        no route left, a base transfer is dropped and retried later)."""
        r.path.clear()
        goal = self.start if r.mode is Mode.TO_BASE else r.meeting_cell
        if r.mode in (Mode.TO_BASE, Mode.TO_MEETING):
            route = self.planner.route(position, goal, self._safe(r, position))
            if route is not None:
                r.path.extend(route[1:])
            elif r.mode is Mode.TO_BASE:
                r.mode = Mode.EXPLORE
                r.retry_at = 0

    def _avoid(self, r: RobotState, cell: int) -> None:
        """Leave ``cell`` out of r's plans for a while (or for good after the last retry)."""
        n = r.failures.get(cell, 0) + 1
        r.failures[cell] = n
        if r.avoid is None:
            r.avoid = np.zeros(self.passable.size, dtype=bool)
        r.avoid[cell] = True
        if n >= self.config.block_retries:
            r.avoid_until[cell] = math.inf
            if not self.given_up[cell]:
                self.given_up[cell] = True
                self._n_given_up += 1
                reach = self.planner.reachable(self.start, self.passable & ~self.given_up)
                self.unreachable = self.accessible & ~reach
        else:
            r.avoid_until[cell] = self._now + self.config.block_cooldown * 2 ** (n - 1)

    def _safe(self, r: RobotState, here: int) -> np.ndarray:
        """The cells r plans over from ``here``: known safe, minus those it leaves out after
        blocked reports, except its own cell (a rover cutting a corner may stand in one)."""
        if r.avoid is None:
            return r.knowledge.safe
        mask = r.knowledge.safe & ~r.avoid
        mask[here] = r.knowledge.safe[here]
        return mask

    def _retry_blocked(self, tick: int) -> None:
        """Cooldowns that have run out: those cells are planned over (retried) again."""
        for r in self.robots:
            if r.avoid is None:
                continue
            for cell, until in list(r.avoid_until.items()):
                if until <= tick:
                    del r.avoid_until[cell]
                    r.avoid[cell] = False

    def yielded(self, k: int, cell: int, position: int | None = None) -> None:
        """Robot k waited: another rover stood in ``cell``. Not a terrain fact: the cell stays
        drivable in its knowledge and the plan stands (the body retries) — unless k has given
        way ``yield_limit`` times without entering a cell: then it goes round (see
        :attr:`ExplorationConfig.yield_limit`)."""
        self.counters.yielded += 1
        self._event(EventKind.YIELDED, k, cell=int(cell))
        r = self.robots[k]
        r.yields += 1
        if position is None or r.yields < self.config.yield_limit or not r.path:
            return
        # Rovers giving way to each other for ever (a livelock): go the other way round.
        r.yields = 0
        nxt = int(r.path[0])
        if nxt not in (self.start, r.meeting_cell, position):
            if r.avoid is None:
                r.avoid = np.zeros(self.passable.size, dtype=bool)
            r.avoid[nxt] = True
            r.avoid_until[nxt] = max(
                r.avoid_until.get(nxt, 0), self._now + self.config.block_cooldown
            )
        self._replan(r, position)

    def lost(self, k: int) -> None:
        """Robot k is out of the mission (tipped over, failed): the data only it held is gone.

        Its copies leave the ledger; cells nobody else holds are unseen again for the team, so
        the run completes only once the others have seen them (they never knew those cells:
        knowledge travels with the data)."""
        r = self.robots[k]
        if r.mode is Mode.LOST:
            return
        r.lost_unique_data = units(self.ledger.unique_per_robot()[k])
        gone = self.ledger.drop(k)
        self.team_seen[gone] = False
        r.cells_lost = int(self.accessible[gone].sum())
        self.accessible_seen -= r.cells_lost
        if self.moves_at_first_loss is None:
            self.moves_at_first_loss = sum(rb.moves for rb in self.robots)
        self.lost_order.append(k)
        self._event(EventKind.LOST, k, value=r.lost_unique_data)
        self._active = [i for i in self._active if i != k]
        r.mode = Mode.LOST
        r.path.clear()
        r.partner = None

    def take_halted(self) -> Sequence[int]:
        """Robots the brain took out of the mission since the last call (stranded): the body
        must stop them. Empty on almost every tick."""
        if not self._to_halt:
            return ()
        out, self._to_halt = self._to_halt, []
        return out

    def _find_stranded(self, links: LinkOracle) -> None:
        """A rover with nothing left to explore that it can reach, no retry pending, and no way
        back to the landing site over the cells it may drive is immobilised, as a Mars rover
        bogged in a pocket is: every way out leads through cells it gave up. It parks for good
        and leaves the active robots; unlike a lost rover it keeps its data (its radio works,
        and what it saw still counts as seen). The others go on without waiting for it; a run
        whose every robot is stranded or lost ends at once as stalled, not through the
        no-progress safety net."""
        for r in self.robots:
            if not r.no_plan or r.mode is not Mode.EXPLORE or r.path or r.avoid is None:
                continue
            if any(until != math.inf for until in r.avoid_until.values()):
                continue  # a cell comes back into its plans soon: it may drive out then
            here = links.position(r.rid)
            if self.planner.route(here, self.start, self._safe(r, here)) is not None:
                continue
            # always in EXPLORE: no partner is waiting for it, and requests to it are declined
            self.stranded.append(r.rid)
            self._event(EventKind.STRANDED, r.rid, cell=int(here))
            self._active = [i for i in self._active if i != r.rid]
            r.mode = Mode.STRANDED
            self._to_halt.append(r.rid)

    def sense(self, k: int, sensed: np.ndarray) -> None:
        """Robot k sees ``sensed``: learn hazards, gain data for cells new to it."""
        r = self.robots[k]
        led = self.ledger
        gained, new_accessible = self._observe(
            sensed,
            self.passable,
            r.knowledge.known,
            r.knowledge.safe,
            led.holders,
            led.bit(k),
            led.values,
            self.team_seen,
            self.accessible,
        )
        self.accessible_seen += new_accessible
        r.cells_found += new_accessible
        if r.mode is Mode.EXPLORE:  # travelling to a transfer is not exploring
            r.new_data += gained

    def communicate(self, tick: int, links: LinkOracle) -> None:
        """Exchanges between partners in range, then threshold checks and requests."""
        self._tick = self._now = tick
        self._retry_blocked(tick)
        if self._n_given_up:  # only cells given up for good can strand a rover
            self._find_stranded(links)
        if self._transfers:
            for key in sorted(self._transfers):
                self._advance(self._transfers[key], links)
        for r in self.robots:
            if r.mode is Mode.TO_BASE:
                if links.short_link(r.rid, BASE):
                    self._contact(r, None, links)
                elif not r.path:
                    self._wait_for_base(r, tick)
            elif r.mode is Mode.TO_MEETING and r.partner is not None:
                p = self.robots[r.partner]
                # A lost partner's radio is dead; the robot cannot tell it from one that is late,
                # so it waits for the meeting's deadline like for any partner that does not come.
                if p.mode is not Mode.LOST and links.short_link(r.rid, p.rid):
                    self._contact(r, p, links)
                elif tick > r.meeting_deadline:
                    self._abort(r, p, tick)
                elif self.config.meeting == "link" and r.rid < p.rid:
                    self._close_in(r, p, links)
        for r in self.robots:
            if r.mode is not Mode.EXPLORE or r.new_data < self.config.connection_time:
                continue
            if self.config.strategy == "base" and tick >= r.retry_at:
                self._go_to_base(r, links, tick)
            elif self.config.strategy == "rendezvous" and tick >= r.retry_at:
                self._request_rendezvous(r, tick, links)

    # ------------------------------------------------------------------ strategies

    def _go_to_base(self, r: RobotState, links: LinkOracle, tick: int) -> None:
        here = links.position(r.rid)
        route = self.planner.route(here, self.start, self._safe(r, here))
        if route is None:  # cannot happen on a grid (it came from there); a blocked cell might
            r.retry_at = tick + self.config.retry_interval
            return
        r.mode = Mode.TO_BASE
        r.path = deque(route[1:])

    def _wait_for_base(self, r: RobotState, tick: int) -> None:
        """At the base, no exchange (an outage, or dropped links): wait ``base_wait`` ticks,
        then explore again and come back after ``base_retry`` ticks (bounded, no livelock)."""
        if r.base_wait_until < 0:
            r.base_wait_until = tick + self.config.base_wait
        elif tick >= r.base_wait_until:
            self._event(EventKind.MEETING_ABORTED, r.rid, BASE, self.start)
            r.mode = Mode.EXPLORE
            r.base_wait_until = -1
            r.retry_at = tick + self.config.base_retry

    def _request_rendezvous(self, r: RobotState, tick: int, links: LinkOracle) -> None:
        """Ask partners (nearest first) over the long-range link; first acceptance wins.

        Messages are small: positions, a list of candidate meeting cells, accept/decline.
        A partner declines when already committed to a transfer ("busy") or when no candidate
        is reachable on its own known safe cells ("unreachable"). With every partner declining,
        the requester keeps exploring and asks again after ``retry_interval`` ticks.
        """
        self.counters.requests += 1
        self._event(EventKind.REQUEST, r.rid)
        here = links.position(r.rid)
        # a lost robot's radio is dead: it never answers
        peers = [
            p
            for p in self.robots
            if p.rid != r.rid and p.mode is not Mode.LOST and links.long_link(r.rid, p.rid)
        ]
        peers.sort(key=lambda p: (self._euclid(here, links.position(p.rid)), p.rid))
        for p in peers:
            if p.mode is not Mode.EXPLORE:
                self.counters.declined_busy += 1
                continue
            agreed = self._agree_meeting(r, p, here, links.position(p.rid))
            if agreed is None:
                self.counters.declined_unreachable += 1
                continue
            cell, cell_p, route_r, route_p = agreed
            deadline = tick + int(self.config.meeting_slack * max(len(route_r), len(route_p))) + 20
            for robot, route, partner, goal in ((r, route_r, p, cell), (p, route_p, r, cell_p)):
                robot.mode = Mode.TO_MEETING
                robot.partner = partner.rid
                robot.meeting_cell = goal
                robot.meeting_deadline = deadline
                robot.path = deque(route[1:])
            # a link meeting's event carries the partner's own cell of the pair
            value = cell_p if self.config.meeting == "link" else None
            self._event(EventKind.MEETING_AGREED, r.rid, p.rid, cell, value)
            return
        r.retry_at = tick + self.config.retry_interval

    def _agree_meeting(
        self, r: RobotState, p: RobotState, here: int, there: int
    ) -> tuple[int, int, list[int], list[int]] | None:
        """(requester's cell, partner's cell, their routes): the meeting minimising the later
        arrival, reachable by both on their own known cells.

        Requester: candidates = cells of its cheapest known route towards the partner's reported
        position (its known safe cell nearest to it), plus the landing site, which every robot
        knows. Partner: the candidate with the least max(its cost, requester's cost) (``paper``:
        both go there), or with ``meeting = link`` the candidate and a cell of its own within
        the meeting range, with the data link predicted up between them
        (:meth:`_link_meeting`)."""
        safe_r = self._safe(r, here)
        known_cells = np.flatnonzero(safe_r)
        w = self.shape[1]
        d2 = (known_cells % w - there % w) ** 2 + (known_cells // w - there // w) ** 2
        toward = int(known_cells[np.argmin(d2)])
        route = self.planner.route(here, toward, safe_r) or [here]
        step = max(1, math.ceil(len(route) / self.config.max_candidates))
        candidates = {c: i for i, c in enumerate(route) if i % step == 0 or i == len(route) - 1}
        routes = {c: route[: i + 1] for c, i in candidates.items()}
        if self.start not in candidates:
            back = self.planner.route(here, self.start, safe_r)
            if back is not None:
                candidates[self.start] = len(back) - 1
                routes[self.start] = back
        safe_p = self._safe(p, there)
        if self.config.meeting == "link":
            return self._link_meeting(candidates, routes, there, safe_p)
        cell = self.planner.best_meeting(there, safe_p, candidates)
        if cell is None:
            return None
        route_p = self.planner.route(there, cell, safe_p)
        if route_p is None:
            return None
        route_r = routes[cell]
        if self.config.meeting_pair:  # one of the two stops next to the meeting cell
            if len(route_p) > 1:
                route_p = route_p[:-1]
            elif len(route_r) > 1:
                route_r = route_r[:-1]
        return cell, cell, route_r, route_p

    def _link_meeting(
        self, offers: dict[int, int], routes: dict[int, list[int]], there: int, safe_p: np.ndarray
    ) -> tuple[int, int, list[int], list[int]] | None:
        """The pair (offered cell a, partner's cell b) minimising (max, sum) of the two
        arrivals (moves), b reachable on the partner's known safe cells, within the meeting
        range of a, and the data link predicted up between them; b != a where robots fill a
        cell (``meeting_pair``). None: no such pair."""
        dist = self.planner.moves_from(there, safe_p)
        h, w = self.shape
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
                if self.config.meeting_pair and b == a:
                    continue
                if best is not None and (max(cost_a, d), cost_a + d) >= best[:2]:
                    break
                if self._meeting_link(a, b):
                    best = (max(cost_a, d), cost_a + d, a, b)
                    break
        if best is None:
            return None
        _, _, a, b = best
        route_p = self.planner.route(there, b, safe_p)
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
        here, there = links.position(r.rid), links.position(p.rid)
        if self._euclid(here, there) < 1.5:  # already next to it: wait for the deadline
            return
        route = self.planner.route_into(here, there, self._safe(r, here))
        if route is None:
            return
        if self.config.meeting_pair:
            route = route[:-1]
        r.meeting_cell = route[-1]
        r.path = deque(route[1:])

    def _in_meeting_range(self, a: int, b: int) -> bool:
        return self._euclid(a, b) <= self.config.meeting_range + 1e-9

    def _contact(self, r: RobotState, p: RobotState | None, links: LinkOracle) -> None:
        """The short link is up at the transfer r drove to: exchange (the paper's, at once), or
        start a timed exchange."""
        if not self.config.timed_exchanges:
            self._exchange(r, p)
            return
        b = None if p is None else p.rid
        t = Transfer(r.rid, b, deque(self.ledger.missing(r.rid, b)))
        t.sent = {r.rid: 0.0, BASE if b is None else b: 0.0}
        self._transfers[r.rid] = t
        for robot in (r, p):
            if robot is not None:
                robot.mode = Mode.EXCHANGING
                robot.path.clear()
        self._advance(t, links, up=True)  # this tick's share: the link was just found up

    def _advance(self, t: Transfer, links: LinkOracle, up: bool = False) -> None:
        """One tick of a timed exchange: data at the link's rate while it is up (cells in
        order, a cell's units as they arrive); it ends when all has moved, or cut short when
        the link drops or an end is lost."""
        r = self.robots[t.a]
        p = None if t.b is None else self.robots[t.b]
        other = BASE if t.b is None else t.b
        ends_ok = r.mode is not Mode.LOST and (p is None or p.mode is not Mode.LOST)
        if not ends_ok or not (up or links.short_link(t.a, other)):
            self._finish(t, complete=False)
            return
        cfg, led = self.config, self.ledger
        budget = links.short_rate(t.a, other) * cfg.tick_seconds / cfg.unit_bytes  # units
        if not budget > 0:
            self._finish(t, complete=False)
            return
        used = 0.0
        a_mask = int(led.bit(t.a))
        while t.queue and budget - used > 1e-12:
            cell, mask = t.queue[0]
            if int(led.holders[cell]) & mask:  # got there by another transfer meanwhile
                t.queue.popleft()  # (two robots at the base at once): nothing left to send
                continue
            sender = other if mask == a_mask else t.a
            take = min(float(led.values[cell]) - led.arrived(cell, mask), budget - used)
            alone = int(led.holders[cell]) == (
                int(led.base_bit) if sender == BASE else int(led.bit(sender))
            )
            used += take
            t.sent[sender] += take
            if led.receive(cell, mask, take):
                t.queue.popleft()
                self._learn(cell, mask, sender)
                if alone and sender != BASE:
                    self.robots[sender].delivered += int(led.values[cell])
        t.units += used
        t.ticks += 1.0 if t.queue else used / budget  # the last tick: only its share
        self._last_progress = self._tick
        if not t.queue:
            self._finish(t, complete=True)

    def _learn(self, cell: int, mask: int, sender: int) -> None:
        """A cell's data has reached ``mask``: its map knowledge travels with it."""
        top = int(self.ledger.base_bit)
        to = self.base if mask == top else self.robots[mask.bit_length() - 1].knowledge
        src = self.base if sender == BASE else self.robots[sender].knowledge
        to.known[cell] = True
        to.safe[cell] |= src.safe[cell]

    def _finish(self, t: Transfer, complete: bool) -> None:
        del self._transfers[t.a]
        c = self.counters
        c.units_moved += t.units
        c.exchange_ticks += t.ticks
        r = self.robots[t.a]
        p = None if t.b is None else self.robots[t.b]
        other = BASE if p is None else p.rid
        if complete:
            c.exchanges += 1
            self._event(EventKind.EXCHANGE, r.rid, other, value=round(t.units, 6))
            # the rest of the maps (known cells without data), as an instantaneous exchange
            if p is None:
                r.knowledge.merge(self.base)
                self.base.merge(r.knowledge)
            else:
                r.knowledge.merge(p.knowledge)
                p.knowledge.safe |= r.knowledge.safe
                p.knowledge.known |= r.knowledge.known
            for robot in (r, p):
                if robot is not None:
                    self._reset(robot)
            return
        c.partial_exchanges += 1
        self._event(EventKind.PARTIAL_EXCHANGE, r.rid, other, value=round(t.units, 6))
        for robot in (r, p):
            if robot is None or robot.mode is Mode.LOST:
                continue
            robot.mode = Mode.EXPLORE
            robot.partner = None
            robot.meeting_cell = -1
            robot.base_wait_until = -1
            robot.path.clear()
            robot.new_data = max(0, robot.new_data - int(t.sent.get(robot.rid, 0.0)))
            robot.retry_at = self._tick + self.config.retry_interval

    def _exchange(self, r: RobotState, p: RobotState | None) -> None:
        self.counters.exchanges += 1
        self._last_progress = self._tick
        self._event(EventKind.EXCHANGE, r.rid, BASE if p is None else p.rid)
        unique = self.ledger.unique_per_robot()  # what each held alone is safe after this
        r.delivered += int(unique[r.rid])
        if p is not None:
            p.delivered += int(unique[p.rid])
        if p is None:
            self.ledger.exchange(r.rid, None)
            r.knowledge.merge(self.base)
            self.base.merge(r.knowledge)
            self._reset(r)
            return
        self.ledger.exchange(r.rid, p.rid)
        r.knowledge.merge(p.knowledge)
        p.knowledge.safe |= r.knowledge.safe
        p.knowledge.known |= r.knowledge.known
        self._reset(r)
        self._reset(p)

    def _abort(self, r: RobotState, p: RobotState, tick: int) -> None:
        self.counters.aborted += 1
        self._event(EventKind.MEETING_ABORTED, r.rid, p.rid, r.meeting_cell)
        for robot in (r, p):
            if robot.mode is Mode.LOST:
                continue
            robot.mode = Mode.EXPLORE
            robot.partner = None
            robot.path.clear()
            robot.retry_at = tick + self.config.retry_interval

    @staticmethod
    def _reset(r: RobotState) -> None:
        r.mode = Mode.EXPLORE
        r.partner = None
        r.meeting_cell = -1
        r.base_wait_until = -1
        r.new_data = 0
        r.path.clear()

    def _euclid(self, a: int, b: int) -> float:
        w = self.shape[1]
        return math.hypot(a % w - b % w, a // w - b // w)
