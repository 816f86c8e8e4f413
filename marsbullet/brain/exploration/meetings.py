"""Meeting bookkeeping: every meeting two robots agree, and how it ended.

A strategy that plans meetings agrees them here (:meth:`Meetings.agree`: both robots drive to
their cells, each knowing its partner and the deadline) and resolves them: the partners met
and exchanged (:meth:`Meetings.met`), an exchange was cut short, or the meeting was aborted at
its deadline (:meth:`Meetings.abort`). ``log`` keeps every meeting with its end, so a test can
ask that each agreed meeting was resolved (docs/strategies.md, "Conformance").
"""

from __future__ import annotations

from collections import deque
from dataclasses import dataclass
from typing import Any

from marsbullet.brain.events import EventKind
from marsbullet.brain.exploration.state import Mode, RobotState

# the ExplorationBrain it serves (not imported: the brain imports this module)
Brain = Any


@dataclass
class Meeting:
    """Robots ``a`` (the requester) and ``b`` meet: ``a`` on ``cell_a``, ``b`` on ``cell_b``,
    by tick ``deadline``; ``end`` how it ended ("" while open) and ``ended`` when."""

    a: int
    b: int
    cell_a: int
    cell_b: int
    agreed: int
    deadline: int
    end: str = ""  # "met", "cut_short" (a timed exchange), "aborted"
    ended: int = -1


class Meetings:
    """The meetings of one run, open and resolved."""

    def __init__(self, brain: Brain) -> None:
        self.brain = brain
        self.log: list[Meeting] = []
        self._open: dict[int, Meeting] = {}  # by each partner's id

    def agree(
        self,
        r: RobotState,
        p: RobotState,
        cells: tuple[int, int],
        routes: tuple[list[int], list[int]],
        deadline: int,
    ) -> Meeting:
        """``r`` and ``p`` drive to their cells (routes start where each stands) and meet."""
        m = Meeting(r.rid, p.rid, cells[0], cells[1], self.brain.tick_now, deadline)
        ends = ((r, routes[0], p, cells[0]), (p, routes[1], r, cells[1]))
        for robot, route, partner, goal in ends:
            robot.mode = Mode.TO_MEETING
            robot.partner = partner.rid
            robot.meeting_cell = goal
            robot.meeting_deadline = deadline
            robot.path = deque(route[1:])
        self.log.append(m)
        self._open[r.rid] = self._open[p.rid] = m
        return m

    def open(self) -> list[Meeting]:
        """Meetings agreed and not yet resolved."""
        return [m for m in self.log if not m.end]

    def _close(self, r: RobotState, p: RobotState | None, end: str) -> None:
        m = self._open.pop(r.rid, None)
        if m is None or p is None or {m.a, m.b} != {r.rid, p.rid}:
            if m is not None:  # not this pair's meeting: it stays open
                self._open[r.rid] = m
            return
        self._open.pop(p.rid, None)
        m.end, m.ended = end, self.brain.tick_now

    def met(self, r: RobotState, p: RobotState | None) -> None:
        self._close(r, p, "met")

    def cut_short(self, r: RobotState, p: RobotState | None) -> None:
        self._close(r, p, "cut_short")

    def abort(self, r: RobotState, p: RobotState, tick: int) -> None:
        """The meeting did not happen by its deadline: both explore again, and may be asked
        (or ask) again after ``retry_interval`` ticks."""
        brain = self.brain
        brain.counters.aborted += 1
        brain.event(EventKind.MEETING_ABORTED, r.rid, p.rid, r.meeting_cell)
        self._close(r, p, "aborted")
        for robot in (r, p):
            if robot.mode is Mode.LOST:
                continue
            robot.mode = Mode.EXPLORE
            robot.partner = None
            robot.path.clear()
            robot.retry_at = tick + brain.config.retry_interval
