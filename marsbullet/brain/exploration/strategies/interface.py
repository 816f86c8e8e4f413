"""The interface every communication strategy implements (docs/strategies.md).

The exploration core (frontiers, planning, knowledge, sensing) calls a strategy at the
moments it decides; a strategy acts through the brain's actions. Moments:

* :meth:`Strategy.threshold` - an exploring robot's new data reached ``connection_time`` (and
  its retry time has passed): seek a transfer, or not;
* :meth:`Strategy.travel` - every tick, for a robot the strategy sent somewhere (mode
  ``to_base`` or ``to_meeting``): is the short link up (exchange), is it late (abort)?
* :meth:`Strategy.exchanged` - an exchange it started has ended (complete or cut short);
* :meth:`Strategy.order` - a policy ordered an exploring robot (the learning environments);
* :meth:`Strategy.goal` / :meth:`Strategy.no_route` - the core re-plans a robot's trip after a
  blocked cell: where is it going, and what if no route is left?
* :meth:`Strategy.lost` - a robot is out of the mission.

Actions (on ``self.brain``, an :class:`~marsbullet.brain.exploration.mission.ExplorationBrain`):
plan a route (``brain.planner.route(here, goal, brain.safe(r, here))``), send a robot on it
(``r.mode``, ``r.path``), exchange when a link is up (``brain.transfers.contact(r, p, links)``;
``p`` None: the base station), agree and resolve meetings (``brain.meetings``), wait (set
``r.retry_at``), report events (``brain.event``) and count (``brain.counters``).
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Any, ClassVar

from marsbullet.brain.exploration.body import LinkOracle
from marsbullet.brain.exploration.state import Order, RobotState

if TYPE_CHECKING:
    from pydantic import BaseModel

# the ExplorationBrain a strategy serves (not imported: the brain imports the strategies)
Brain = Any


class Strategy:
    """A communication strategy. Subclass it, give it a ``name``, override the moments it
    decides (every one has a do-nothing default), and register it
    (:func:`marsbullet.brain.exploration.strategies.register_strategy`).

    ``Options``: a pydantic model of the strategy's own parameters (None: it has none); a run
    gives them as ``strategy_options``, validated by this model, and the strategy reads them
    as ``self.options`` (an ``Options`` instance, or None)."""

    name: ClassVar[str] = ""
    #: the strategy plans meeting points (the run's ``meeting`` rule applies to it)
    meetings: ClassVar[bool] = False
    #: the policy orders it carries out (:class:`~.state.Order`; trips are the core's)
    orders: ClassVar[frozenset[Order]] = frozenset()
    Options: ClassVar[type[BaseModel] | None] = None

    def __init__(self, brain: Brain, options: Any = None) -> None:
        self.brain = brain
        self.options = options

    def threshold(self, r: RobotState, tick: int, links: LinkOracle) -> None:
        """Robot ``r`` (exploring) has gathered ``connection_time`` new data units."""

    def travel(self, r: RobotState, tick: int, links: LinkOracle) -> None:
        """Robot ``r`` is on a trip this strategy sent it on (each tick, after its moves)."""

    def order(self, r: RobotState, order: Order, tick: int, links: LinkOracle) -> None:
        """A policy ordered exploring robot ``r`` to do ``order`` (one of :attr:`orders`)."""

    def exchanged(self, r: RobotState, p: RobotState | None, complete: bool) -> None:
        """An exchange between ``r`` and ``p`` (None: the base) ended - complete, or cut short
        (a timed exchange whose link dropped); both ends are exploring again."""

    def goal(self, r: RobotState) -> int | None:
        """The cell ``r`` is driving to for a transfer (None: it is not on such a trip)."""
        return None

    def no_route(self, r: RobotState) -> None:
        """No route is left to :meth:`goal` (a blocked cell): by default ``r`` stays put and
        the meeting's deadline decides."""

    def lost(self, k: int) -> None:
        """Robot ``k`` is out of the mission (its radio is dead; partners find out by
        waiting)."""

    def stats(self) -> dict[str, Any]:
        """Counters of its own for the record (default none: the brain's counters are kept
        for every strategy)."""
        return {}
