"""The episode loop (dm_control's composer environment is the model).

A tick reads in five lines::

    hooks.before_tick(episode, tick)
    episode.tick(tick + 1)                  # the brain decides, the body acts, the brain hears
    for event in episode.drain_events(): hooks.on_event(episode, event)
    hooks.after_tick(episode, tick + 1)
    termination = episode.termination()    # completed | stalled | None (go on)

Hook points (:data:`HOOK_NAMES`): ``on_start`` (after the episode's start, before the first
tick), ``before_tick``, ``after_tick``, ``on_event`` and ``on_end``. A hook subclasses
:class:`Hook` and overrides only what it needs; the loop calls only overridden methods, so an
unused hook point costs nothing (the grid body runs thousands of ticks per second).
"""

from __future__ import annotations

from collections.abc import Iterable, Sequence
from dataclasses import dataclass
from enum import StrEnum
from typing import Protocol

from marsbullet.brain.events import Event


class Termination(StrEnum):
    """Why an episode ended; the value is what records store as ``termination``."""

    COMPLETED = "completed"  # the mission's goal is reached
    STALLED = "stalled"  # the mission cannot go on (e.g. every robot lost)
    MAX_TICKS = "max_steps"  # the tick budget ran out


@dataclass(frozen=True)
class Outcome:
    termination: Termination
    ticks: int  # ticks run (the ``steps`` metric)


class Episode(Protocol):
    """One run of a mission on a body: the loop's only view of it."""

    def start(self) -> None: ...  # put the robots in place and take the first look

    def tick(self, tick: int) -> None: ...  # run tick number ``tick`` (1-based)

    def drain_events(self) -> list[Event]: ...  # events since the last call, oldest first

    def termination(self) -> Termination | None: ...  # None while the mission goes on


class Hook:
    """Base class of episode observers. Override any of the methods in :data:`HOOK_NAMES`."""

    def on_start(self, episode: Episode) -> None:
        """After ``episode.start()``, before the first tick."""

    def before_tick(self, episode: Episode, tick: int) -> None:
        """Before tick ``tick + 1``: ``tick`` ticks have run so far."""

    def after_tick(self, episode: Episode, tick: int) -> None:
        """After tick ``tick`` and its events."""

    def on_event(self, episode: Episode, event: Event) -> None:
        """An event the brain (or a body, through the brain) reported during a tick."""

    def on_end(self, episode: Episode, outcome: Outcome) -> None:
        """Once, after the last tick."""


HOOK_NAMES = ("on_start", "before_tick", "after_tick", "on_event", "on_end")


def _bound(hooks: Sequence[Hook], name: str) -> list:
    """The hooks' methods for one hook point, skipping those left as :class:`Hook`'s no-op."""
    base = getattr(Hook, name)
    return [getattr(h, name) for h in hooks if getattr(type(h), name, base) is not base]


def run_episode(episode: Episode, hooks: Iterable[Hook] = (), max_ticks: int = 10**9) -> Outcome:
    """Run ``episode`` until its mission terminates or ``max_ticks`` ticks have run."""
    if max_ticks < 0:
        raise ValueError(f"max_ticks must be >= 0, got {max_ticks}")
    hooks = list(hooks)
    on_start, before, after, on_event, on_end = (_bound(hooks, n) for n in HOOK_NAMES)
    episode.start()
    for fn in on_start:
        fn(episode)
    drain, step, decide = episode.drain_events, episode.tick, episode.termination
    _dispatch(episode, drain(), on_event)
    tick = 0
    termination = decide()
    while termination is None:
        if tick >= max_ticks:
            termination = Termination.MAX_TICKS
            break
        for fn in before:
            fn(episode, tick)
        tick += 1
        step(tick)
        events = drain()
        if events:
            _dispatch(episode, events, on_event)
        for fn in after:
            fn(episode, tick)
        termination = decide()
    outcome = Outcome(termination, tick)
    for fn in on_end:
        fn(episode, outcome)
    return outcome


def _dispatch(episode: Episode, events: list[Event], on_event: list) -> None:
    for event in events:
        for fn in on_event:
            fn(episode, event)
