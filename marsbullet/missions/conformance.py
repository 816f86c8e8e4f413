"""The conformance kit every communication strategy passes (docs/strategies.md).

:func:`check_strategy` runs a strategy through short exploration runs and raises
:class:`ConformanceError` (an ``AssertionError``: a failed pytest assertion) naming the first
rule broken:

* **data conservation**: the ledger never changes a cell's data value; a robot or the base
  holds only data of cells the team has seen; and no holder ever loses a cell it held, unless
  it is a lost robot (exchanges copy, they never move data away);
* **no exchange without a link**: every completed exchange is between ends whose short link is
  up at that tick (a partial exchange is one the link cut);
* **every agreed meeting resolved**: every ``meeting_agreed`` event is a meeting in the brain's
  bookkeeping, and each meeting ends (met, cut short, aborted) by its deadline unless both
  ends are lost or still exchanging; a ``met`` meeting has its exchange;
* **determinism by seed**: the same seed gives the same record, byte for byte (wall-clock
  ``timing`` aside).

Use it in a test::

    from marsbullet.missions.conformance import check_strategy

    def test_my_strategy_conforms():
        check_strategy("mine", {"radius": 10})
"""

from __future__ import annotations

from collections.abc import Iterable
from typing import Any

import numpy as np

from marsbullet.brain.events import BASE, EventKind
from marsbullet.episode import Hook

__all__ = ["ConformanceError", "ConformanceWatch", "check_strategy"]


class ConformanceError(AssertionError):
    """A strategy broke one of the kit's rules (the message says which, where and when)."""


class ConformanceWatch(Hook):
    """A hook that checks the rules while a run goes on (add it to any exploration run)."""

    def __init__(self) -> None:
        self.exchanges: list[tuple[int, int, int]] = []  # (tick, robot, partner)
        self.agreed = 0
        self.checked_ticks = 0

    def _fail(self, tick: int, rule: str, what: str) -> None:
        raise ConformanceError(f"{rule}, tick {tick}: {what}")

    def on_start(self, episode: Any) -> None:
        led = episode.brain.ledger
        self._values = np.array(led.values, copy=True)
        self._holders = np.array(led.holders, copy=True)

    def on_event(self, episode: Any, event: Any) -> None:
        kind = event.kind
        if kind == EventKind.EXCHANGE:
            other = BASE if event.partner is None else int(event.partner)
            if not episode.links.short_link(event.robot, other):
                self._fail(event.tick, "exchange without a link", f"{event.robot}-{other}")
            self.exchanges.append((event.tick, event.robot, other))
        elif kind == EventKind.MEETING_AGREED:
            self.agreed += 1

    def after_tick(self, episode: Any, tick: int) -> None:
        brain = episode.brain
        led = brain.ledger
        if not np.array_equal(led.values, self._values):
            self._fail(tick, "data conservation", "a cell's data value changed")
        held = np.asarray(led.holders) != 0
        if np.any(held & ~brain.team_seen):
            cells = np.flatnonzero(held & ~brain.team_seen)[:5].tolist()
            self._fail(tick, "data conservation", f"data of cells nobody has seen: {cells}")
        holders = np.asarray(led.holders)
        lost = 0
        for k in range(brain.n_robots):
            if brain.is_lost(k):
                lost |= int(led.bit(k))
        dropped = self._holders & ~holders & ~np.asarray(lost, dtype=holders.dtype)
        if np.any(dropped):
            cells = np.flatnonzero(dropped)[:5].tolist()
            self._fail(tick, "data conservation", f"holders lost the data of cells {cells}")
        self._holders = holders.copy()
        for m in brain.meetings.open():
            ends = [brain.robots[m.a].mode.value, brain.robots[m.b].mode.value]
            if "exchanging" in ends or ends == ["lost", "lost"]:
                continue
            if tick > m.deadline + 1:
                self._fail(tick, "meeting not resolved", f"{m.a}-{m.b}, deadline {m.deadline}")
        self.checked_ticks += 1

    def on_end(self, episode: Any, outcome: Any) -> None:
        log = episode.brain.meetings.log
        if self.agreed != len(log):
            what = f"{self.agreed} agreed, {len(log)} kept"
            self._fail(outcome.ticks, "meeting bookkeeping", what)
        done = {(t, min(a, b), max(a, b)) for t, a, b in self.exchanges}
        for m in log:
            if m.end == "met" and (m.ended, min(m.a, m.b), max(m.a, m.b)) not in done:
                self._fail(m.ended, "meeting bookkeeping", f"{m.a}-{m.b} met without exchange")


def _runs(
    strategy: str, options: dict[str, Any] | None, seeds: Iterable[int], robots: Iterable[int],
    bodies: Iterable[str], params: dict[str, Any],
) -> list[tuple[dict[str, Any], int]]:  # fmt: skip
    out = []
    for body in bodies:
        side = 16 if body == "physics" else 24  # cells: a physics run takes seconds, not minutes
        base = {"map": "random", "size": (side, side), "connection_time": 40.0, **params}
        for n in robots:
            p = {**base, "body": body, "robots": n, "strategy": strategy}
            if options:
                p["strategy_options"] = dict(options)
            out.extend((p, s) for s in seeds)
    return out


def check_strategy(
    strategy: str,
    options: dict[str, Any] | None = None,
    *,
    seeds: Iterable[int] = (0, 1),
    robots: Iterable[int] = (1, 3),
    bodies: Iterable[str] = ("grid",),
    **params: Any,
) -> list[dict[str, Any]]:
    """Run ``strategy`` (with its ``options``) for every body x robots x seed on a small
    generated map (``params`` override the run's other parameters: ``map``, ``size``,
    ``connection_time``, ...), checking every rule; the first seed of each setting twice
    (determinism). Returns the records; raises :class:`ConformanceError`."""
    from marsbullet.missions.exploration import Params, run
    from marsbullet.sweep.spec import canonical_json

    records = []
    firsts: set[str] = set()
    for p, seed in _runs(strategy, options, tuple(seeds), tuple(robots), tuple(bodies), params):
        watch = ConformanceWatch()
        record = run(Params(**p), seed, hooks=[watch])
        if watch.checked_ticks == 0:
            raise ConformanceError(f"{p}: the run checked no tick")
        record.pop("timing", None)
        setting = canonical_json({k: v for k, v in p.items()})
        if setting not in firsts:
            firsts.add(setting)
            again = run(Params(**p), seed)
            again.pop("timing", None)
            if canonical_json(again) != canonical_json(record):
                raise ConformanceError(f"not deterministic by seed: {p}, seed {seed}")
        records.append(record)
    return records
