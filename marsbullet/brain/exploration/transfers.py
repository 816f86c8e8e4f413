"""The transfer ledger: data and map knowledge moving between robots and the base station.

Strategies decide *when* and *with whom* robots exchange; this object carries exchanges out and
keeps their accounts, the same for every strategy: the paper's instantaneous exchange (both
ends leave with the union of what they held), or a timed exchange at the short link's
throughput (cells in order, cut short when the link drops or an end is lost). The data itself
- which robot holds which cell - is the :class:`~.knowledge.DataLedger`; a data unit is never
created or destroyed here, only copied (docs/strategies.md, "Conformance").
"""

from __future__ import annotations

from collections import deque
from dataclasses import dataclass, field
from typing import Any

from marsbullet.brain.events import BASE, EventKind
from marsbullet.brain.exploration.body import LinkOracle
from marsbullet.brain.exploration.knowledge import DataLedger, MapKnowledge
from marsbullet.brain.exploration.state import Mode, RobotState

# the ExplorationBrain it serves (not imported: the brain imports this module)
Brain = Any


@dataclass
class Transfer:
    """A timed exchange under way between robot ``a`` and ``b`` (None: the base)."""

    a: int
    b: int | None
    queue: deque  # (cell, receiver mask) still to move, in sending order
    units: float = 0.0  # data units moved so far
    ticks: float = 0.0  # link time used so far [ticks]
    sent: dict[int, float] = field(default_factory=dict)  # units each end sent (BASE: base)


class TransferLedger:
    """Exchanges of one run: ``data`` (who holds which cell), the base station's map
    ``base``, the timed exchanges under way, and the counters of the brain."""

    def __init__(self, brain: Brain, data: DataLedger, n_cells: int) -> None:
        self.brain = brain
        self.data = data
        self.base = MapKnowledge(n_cells)  # the base station's map
        self.timed: dict[int, Transfer] = {}  # timed exchanges under way, by robot a

    def contact(self, r: RobotState, p: RobotState | None, links: LinkOracle) -> None:
        """The short link is up between ``r`` and ``p`` (None: the base station): exchange
        (the paper's, at once), or start a timed exchange."""
        if not self.brain.config.timed_exchanges:
            self.exchange(r, p)
            return
        b = None if p is None else p.rid
        t = Transfer(r.rid, b, deque(self.data.missing(r.rid, b)))
        t.sent = {r.rid: 0.0, BASE if b is None else b: 0.0}
        self.timed[r.rid] = t
        for robot in (r, p):
            if robot is not None:
                robot.mode = Mode.EXCHANGING
                robot.path.clear()
        self.advance(t, links, up=True)  # this tick's share: the link was just found up

    def advance_all(self, links: LinkOracle) -> None:
        for key in sorted(self.timed):
            self.advance(self.timed[key], links)

    def advance(self, t: Transfer, links: LinkOracle, up: bool = False) -> None:
        """One tick of a timed exchange: data at the link's rate while it is up (cells in
        order, a cell's units as they arrive); it ends when all has moved, or cut short when
        the link drops or an end is lost."""
        brain = self.brain
        r = brain.robots[t.a]
        p = None if t.b is None else brain.robots[t.b]
        other = BASE if t.b is None else t.b
        ends_ok = r.mode is not Mode.LOST and (p is None or p.mode is not Mode.LOST)
        if not ends_ok or not (up or links.short_link(t.a, other)):
            self._finish(t, complete=False)
            return
        cfg, led = brain.config, self.data
        budget = links.short_rate(t.a, other) * cfg.tick_seconds / cfg.unit_bytes  # units
        if not budget > 0:
            self._finish(t, complete=False)
            return
        used = 0.0
        a_mask = int(led.bit(t.a))
        while t.queue and budget - used > 1e-12:
            cell, mask = t.queue[0]
            if int(led.holders[cell]) & mask:  # another exchange brought it meanwhile (two
                t.queue.popleft()  # robots at the base at once): nothing left to send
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
                    brain.robots[sender].delivered += int(led.values[cell])
        t.units += used
        t.ticks += 1.0 if t.queue else used / budget  # the last tick: only its share
        brain.progress()
        if not t.queue:
            self._finish(t, complete=True)

    def _learn(self, cell: int, mask: int, sender: int) -> None:
        """A cell's data has reached ``mask``: its map knowledge travels with it."""
        robots = self.brain.robots
        top = int(self.data.base_bit)
        to = self.base if mask == top else robots[mask.bit_length() - 1].knowledge
        src = self.base if sender == BASE else robots[sender].knowledge
        to.known[cell] = True
        to.safe[cell] |= src.safe[cell]

    def _finish(self, t: Transfer, complete: bool) -> None:
        brain = self.brain
        del self.timed[t.a]
        c = brain.counters
        c.units_moved += t.units
        c.exchange_ticks += t.ticks
        r = brain.robots[t.a]
        p = None if t.b is None else brain.robots[t.b]
        other = BASE if p is None else p.rid
        if complete:
            c.exchanges += 1
            brain.event(EventKind.EXCHANGE, r.rid, other, value=round(t.units, 6))
            # the rest of the maps (known cells without data), as an instantaneous exchange
            self._merge_maps(r, p)
            brain.meetings.met(r, p)
            for robot in (r, p):
                if robot is not None:
                    reset(robot)
            brain.strategy.exchanged(r, p, True)
            return
        c.partial_exchanges += 1
        brain.event(EventKind.PARTIAL_EXCHANGE, r.rid, other, value=round(t.units, 6))
        brain.meetings.cut_short(r, p)
        for robot in (r, p):
            if robot is None or robot.mode is Mode.LOST:
                continue
            robot.mode = Mode.EXPLORE
            robot.partner = None
            robot.meeting_cell = -1
            robot.base_wait_until = -1
            robot.path.clear()
            robot.new_data = max(0, robot.new_data - int(t.sent.get(robot.rid, 0.0)))
            robot.retry_at = brain.tick_now + brain.config.retry_interval
        brain.strategy.exchanged(r, p, False)

    def exchange(self, r: RobotState, p: RobotState | None) -> None:
        """The paper's exchange, at once: both ends leave with the union of their data."""
        brain = self.brain
        brain.counters.exchanges += 1
        brain.progress()
        brain.event(EventKind.EXCHANGE, r.rid, BASE if p is None else p.rid)
        unique = self.data.unique_per_robot()  # what each held alone is safe after this
        r.delivered += int(unique[r.rid])
        if p is not None:
            p.delivered += int(unique[p.rid])
        self.data.exchange(r.rid, None if p is None else p.rid)
        self._merge_maps(r, p)
        brain.meetings.met(r, p)
        reset(r)
        if p is not None:
            reset(p)
        brain.strategy.exchanged(r, p, True)

    def _merge_maps(self, r: RobotState, p: RobotState | None) -> None:
        if p is None:
            r.knowledge.merge(self.base)
            self.base.merge(r.knowledge)
            return
        r.knowledge.merge(p.knowledge)
        p.knowledge.safe |= r.knowledge.safe
        p.knowledge.known |= r.knowledge.known


def reset(r: RobotState) -> None:
    """After a completed transfer: exploring again, nothing new since."""
    r.mode = Mode.EXPLORE
    r.partner = None
    r.meeting_cell = -1
    r.base_wait_until = -1
    r.new_data = 0
    r.path.clear()
