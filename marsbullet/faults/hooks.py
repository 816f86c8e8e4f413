"""Applying a fault schedule to an exploration episode, identically on every body.

:class:`FaultHook` is an episode hook (:mod:`marsbullet.episode.loop`):

* ``on_start`` wraps ``episode.links`` (what the brain's ``communicate`` queries) in
  :class:`FaultyLinks` when the schedule has link faults (dropout, burst, base-down);
* ``before_tick`` loses robots (``episode.lose``: brain and body) and stalls motors
  (``episode.body.stall``, physics only) at their ticks.

Randomness (``lose:any``, tick ranges, link failures) comes from the run's own ``faults`` seed
streams, so the other streams — and so a fault-free run — never change.
"""

from __future__ import annotations

from collections import defaultdict
from collections.abc import Sequence

import numpy as np

from marsbullet.brain.exploration.body import BASE, LinkOracle
from marsbullet.core.seeding import Streams
from marsbullet.episode.loop import Hook
from marsbullet.faults.spec import FaultSpec

SCHEDULE_STREAM = 0  # ``faults`` stream index: who is lost when
LINK_STREAM = 1  # ``faults`` stream index: link failures


class FaultyLinks:
    """A :class:`LinkOracle` over another one that takes links down as the schedule says.

    A check the wrapped oracle answers "up" is dropped (and counted in ``dropped``) when the base
    is down (either end is the base during a ``base-down`` interval), or by the link model:
    ``dropout`` (i.i.d. per check) or ``burst`` (a Gilbert-Elliott channel per link — one per
    unordered pair and radio —, stepped at every check of that link).
    """

    def __init__(
        self,
        inner: LinkOracle,
        specs: Sequence[FaultSpec],
        rng: np.random.Generator,
    ) -> None:
        self.inner = inner
        self.rng = rng
        self.tick = 0  # the tick being run; set by the hook before each tick
        self.base_down = [(s.t0, s.t1) for s in specs if s.kind == "base-down"]
        self.dropout = next((s.p for s in specs if s.kind == "dropout"), 0.0)
        burst = next((s for s in specs if s.kind == "burst"), None)
        self.burst = None if burst is None else (burst.p, burst.q)
        self.bad: dict[tuple[str, int, int], bool] = {}  # burst channel states (True: bad)
        self.dropped = 0

    def position(self, k: int) -> int:
        return self.inner.position(k)

    def _up(self, radio: str, a: int, b: int) -> bool:
        if (a == BASE or b == BASE) and any(t0 <= self.tick <= t1 for t0, t1 in self.base_down):
            return False
        if self.burst is not None:
            key = (radio, min(a, b), max(a, b))
            bad = self.bad.get(key, False)
            p_bad, p_good = self.burst
            if self.rng.random() < (p_good if bad else p_bad):
                bad = not bad
            self.bad[key] = bad
            return not bad
        return not (self.dropout > 0 and self.rng.random() < self.dropout)

    def _check(self, radio: str, a: int, b: int, up: bool) -> bool:
        if not up:
            return False
        if self._up(radio, a, b):
            return True
        self.dropped += 1
        return False

    def short_link(self, a: int, b: int) -> bool:
        return self._check("short", a, b, self.inner.short_link(a, b))

    def long_link(self, a: int, b: int) -> bool:
        return self._check("long", a, b, self.inner.long_link(a, b))

    def short_rate(self, a: int, b: int) -> float:
        return self.inner.short_rate(a, b)  # asked only while the short link is up


class FaultHook(Hook):
    """The episode hook that applies a parsed schedule (see :mod:`marsbullet.faults.spec`)."""

    def __init__(self, specs: Sequence[FaultSpec], streams: Streams, n_robots: int) -> None:
        self.specs = list(specs)
        self.streams = streams
        rng = streams.rng("faults", SCHEDULE_STREAM)
        self.losses: dict[int, list[int]] = defaultdict(list)  # tick -> robots lost before it
        self.stalls: dict[int, list[tuple[int, int]]] = defaultdict(list)
        chosen: set[int] = set()
        for s in self.specs:
            if s.kind == "lose":
                robot = s.robot
                if robot < 0:  # any: a robot no earlier spec picked (if one is left)
                    free = [k for k in range(n_robots) if k not in chosen] or list(range(n_robots))
                    robot = int(free[rng.integers(len(free))])
                tick = s.t0 if s.t0 == s.t1 else int(rng.integers(s.t0, s.t1 + 1))
                chosen.add(robot)
                self.losses[tick].append(robot)
            elif s.kind == "stall":
                self.stalls[s.t0].append((s.robot, s.duration))
        self.links: FaultyLinks | None = None

    @property
    def schedule(self) -> list[tuple[int, int]]:
        """(tick, robot) of every scheduled loss, after the draws."""
        return sorted((t, k) for t, ks in self.losses.items() for k in ks)

    @property
    def dropped_links(self) -> int:
        return 0 if self.links is None else self.links.dropped

    def on_start(self, episode) -> None:
        if any(s.kind in ("dropout", "burst", "base-down") for s in self.specs):
            self.links = FaultyLinks(
                episode.links, self.specs, self.streams.rng("faults", LINK_STREAM)
            )
            episode.links = self.links

    def before_tick(self, episode, tick: int) -> None:
        now = tick + 1  # the tick about to run
        if self.links is not None:
            self.links.tick = now
        for k in self.losses.get(now, ()):
            episode.lose(k)
        for k, ticks in self.stalls.get(now, ()):
            episode.body.stall(k, ticks)
