"""The exploration brain's state: its settings, the robots' modes and per-robot state,
the protocol counters, and what a policy or a hook sees of a robot."""

from __future__ import annotations

from collections import deque
from dataclasses import dataclass, field
from enum import Enum
from typing import Any, Literal

import numpy as np

from marsbullet.brain.exploration.frontier import FrontierPolicy
from marsbullet.brain.exploration.knowledge import MapKnowledge

# Who picks an exploring robot's next trip: the brain itself (every run command), or a policy
# that orders it (the learning environments, marsbullet.envs) — the protocol stays the brain's.
Goals = Literal["brain", "policy"]


class Mode(Enum):
    EXPLORE = "explore"
    TO_BASE = "to_base"
    TO_MEETING = "to_meeting"
    EXCHANGING = "exchanging"  # a timed exchange is under way (it stays put until it ends)
    LOST = "lost"  # tipped over or otherwise out of the mission (physics body)
    STRANDED = "stranded"  # cannot drive out of where it stands: parked, keeps its data


#: Modes of a robot a strategy sent on a trip: the strategy is asked about it every tick.
TRAVELLING = frozenset({Mode.TO_BASE, Mode.TO_MEETING})


@dataclass(frozen=True)
class ExplorationConfig:
    """Brain settings (cells and ticks). Defaults are the documented reproduction settings."""

    # The communication strategy, by its registered name (:mod:`.strategies`), and its own
    # options, validated by the strategy (None: it has none, or all at their defaults).
    strategy: str = "rendezvous"
    strategy_options: Any = None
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
