"""What the exploration brain answers: queries for bodies, missions, hooks and recorders, and
the policy interface of the learning environments (orders, frontier targets, local views).

A mixin of :class:`~marsbullet.brain.exploration.mission.ExplorationBrain`, kept apart so the
decision logic reads on its own; nothing here decides anything.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from marsbullet.brain.events import Event
from marsbullet.brain.exploration.body import LinkOracle
from marsbullet.brain.exploration.state import Mode, Order, RobotView


class BrainQueries:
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
            if order in self.strategy.orders:
                self.strategy.order(r, order, tick, links)
            elif order is Order.OWN:
                if not r.path:
                    self._plan_trip(r, here, self.config.frontier)
            else:
                r.path.clear()
                if order is Order.NEAREST:
                    self._plan_trip(r, here, "nearest")
                else:
                    route = self.planner.route_into(here, cell, self.safe(r, here))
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
            position, self.safe(r, position), ~known, n, spread, reach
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
