"""The exploration brain: per-robot state machines over grid cells, and the exploration core.

Written once over grid cells; a body moves the robots. The call order between brain and body
is :class:`marsbullet.episode.exploration.ExplorationEpisode`; the body protocol is
:class:`marsbullet.brain.exploration.body.ExplorationBody`. Nothing outside the brain reads its
fields: bodies, missions and hooks use the query methods (:meth:`ExplorationBrain.is_lost`,
:meth:`~ExplorationBrain.stats`, :meth:`~ExplorationBrain.robot_view`, ...) and the events the
brain reports (:mod:`marsbullet.brain.events`).

The core here - frontiers, planning, knowledge, sensing, blocked cells, losses - knows no
communication strategy: the run's strategy (``config.strategy``, by name from
:mod:`marsbullet.brain.exploration.strategies`) is called at the moments it decides, and
exchanges and meetings are kept by their own objects (:mod:`.transfers`, :mod:`.meetings`).
"""

from __future__ import annotations

import math
from collections import deque
from collections.abc import Callable, Sequence

import numpy as np

from marsbullet.brain.events import BASE, Event, EventKind
from marsbullet.brain.exploration.body import LinkOracle
from marsbullet.brain.exploration.frontier import FrontierPolicy, plan_to_frontier
from marsbullet.brain.exploration.knowledge import DataLedger, MapKnowledge, units
from marsbullet.brain.exploration.meetings import Meetings
from marsbullet.brain.exploration.queries import BrainQueries
from marsbullet.brain.exploration.state import (
    TRAVELLING,
    Counters,
    ExplorationConfig,
    Goals,
    Mode,
    Order,
    RobotState,
    RobotView,
)
from marsbullet.brain.exploration.strategies import get_strategy
from marsbullet.brain.exploration.transfers import TransferLedger
from marsbullet.brain.kernels import Backend, load
from marsbullet.brain.planner import Planner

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


class ExplorationBrain(BrainQueries):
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
        # robots on these two cells? (None: range only; read by strategies that meet)
        self.meeting_link = meeting_link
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
        self.ledger = DataLedger(cell_values, n_robots, kernels)
        self.transfers = TransferLedger(self, self.ledger, n)
        self.base: MapKnowledge = self.transfers.base  # the base station's map
        self.meetings = Meetings(self)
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
        # the communication strategy, last: it may read anything above
        self.strategy = get_strategy(config.strategy)(self, config.strategy_options)

    # ------------------------------------------------------------------ body interface

    def path(self, k: int, position: int) -> deque:
        """Cells robot k should drive next (plans a new exploration trip if it has none, unless
        a policy orders its trips)."""
        r = self.robots[k]
        if not r.path and r.mode is Mode.EXPLORE and self._plans_trips:
            self._plan_trip(r, position, self.config.frontier)
        return r.path

    def _plan_trip(self, r: RobotState, position: int, policy: FrontierPolicy) -> None:
        known, safe = r.knowledge.known, self.safe(r, position)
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
        self.event(EventKind.BLOCKED, k, cell=int(r.path[0]) if r.path else int(position))
        if r.path:
            cell = int(r.path[0])
            if cell not in (self.start, r.meeting_cell, position):
                self._avoid(r, cell)
        self._replan(r, position)

    def _replan(self, r: RobotState, position: int) -> None:
        """Drop r's path: a new exploration trip follows, or a new route to the goal of its
        transfer trip (with no route left, the strategy decides: :meth:`Strategy.no_route`)."""
        r.path.clear()
        goal = self.strategy.goal(r) if r.mode in TRAVELLING else None
        if goal is not None:
            route = self.planner.route(position, goal, self.safe(r, position))
            if route is not None:
                r.path.extend(route[1:])
            else:
                self.strategy.no_route(r)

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

    def safe(self, r: RobotState, here: int) -> np.ndarray:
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
        self.event(EventKind.YIELDED, k, cell=int(cell))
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
        self.event(EventKind.LOST, k, value=r.lost_unique_data)
        self._active = [i for i in self._active if i != k]
        r.mode = Mode.LOST
        r.path.clear()
        r.partner = None
        self.strategy.lost(k)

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
            if self.planner.route(here, self.start, self.safe(r, here)) is not None:
                continue
            # always in EXPLORE: no partner is waiting for it, and requests to it are declined
            self.stranded.append(r.rid)
            self.event(EventKind.STRANDED, r.rid, cell=int(here))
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
        """Timed exchanges under way, the strategy's trips (exchanges when a link is up,
        deadlines), then threshold checks (the strategy decides what a robot does)."""
        self._tick = self._now = tick
        self._retry_blocked(tick)
        if self._n_given_up:  # only cells given up for good can strand a rover
            self._find_stranded(links)
        if self.transfers.timed:
            self.transfers.advance_all(links)
        strategy = self.strategy
        to_base, to_meeting = Mode.TO_BASE, Mode.TO_MEETING  # TRAVELLING, without Enum hashing
        for r in self.robots:
            mode = r.mode
            if mode is to_base or mode is to_meeting:
                strategy.travel(r, tick, links)
        threshold = self.config.connection_time
        for r in self.robots:
            if r.mode is Mode.EXPLORE and r.new_data >= threshold and tick >= r.retry_at:
                strategy.threshold(r, tick, links)

    # ------------------------------------------------------------------ for strategies

    @property
    def tick_now(self) -> int:
        """The tick of the brain's last :meth:`communicate` (the transfer clock)."""
        return self._tick

    def progress(self) -> None:
        """Something happened (a cell entered, data moved): the stall clock starts again."""
        self._last_progress = self._tick

    def event(self, kind: EventKind, robot: int, partner=None, cell=None, value=None) -> None:
        """Report an event (stamped with the tick being run)."""
        self.events.append(Event(self._now, kind, robot, partner, cell, value))

    def euclid(self, a: int, b: int) -> float:
        """Distance between cells ``a`` and ``b`` in cells."""
        w = self.shape[1]
        return math.hypot(a % w - b % w, a // w - b // w)
