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
from typing import Any, Protocol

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


def check_run_inputs(params: Any, model: type, hooks: Any) -> tuple[Any, list[Hook]]:
    """A run command's Python arguments checked at its boundary: ``params`` a ``model``
    instance (a dict is built through it, so its errors name the field), ``hooks`` a sequence
    of :class:`Hook`; InputError naming ``params`` or ``hooks`` otherwise."""
    from collections.abc import Mapping

    from marsbullet.core.config import validate
    from marsbullet.core.errors import InputError

    if isinstance(params, Mapping):
        params = validate(model, dict(params))
    elif not isinstance(params, model):
        raise InputError("params", f"expected {model.__module__}.Params, got {params!r}")
    if isinstance(hooks, (str, bytes)) or not isinstance(hooks, Sequence):
        raise InputError("hooks", f"expected a sequence of Hook objects, got {hooks!r}")
    for hook in hooks:
        if not isinstance(hook, Hook):
            raise InputError("hooks", f"expected Hook objects, got {hook!r}")
    return params, list(hooks)


def _bound(hooks: Sequence[Hook], name: str) -> list:
    """The hooks' methods for one hook point, skipping those left as :class:`Hook`'s no-op."""
    base = getattr(Hook, name)
    return [getattr(h, name) for h in hooks if getattr(type(h), name, base) is not base]


class EpisodeRun:
    """The episode loop, one tick at a time: :func:`run_episode` and the learning environments
    (:mod:`marsbullet.envs`) both drive it, so there is one loop, whoever steps it.

    ``start()`` puts the robots in place and calls ``on_start``; each ``step()`` runs one tick
    with its hooks; once the mission terminates or the budget runs out the run ends
    (``on_end`` is called once) and :attr:`outcome` is set. Both return whether the run goes on.
    """

    def __init__(self, episode: Episode, hooks: Iterable[Hook] = (), max_ticks: int = 10**9):
        if max_ticks < 0:
            raise ValueError(f"max_ticks must be >= 0, got {max_ticks}")
        self.episode = episode
        self.hooks = list(hooks)
        self.max_ticks = max_ticks
        self.tick = 0  # ticks run so far
        self.termination: Termination | None = None
        self.outcome: Outcome | None = None
        self._started = False
        on_start, before, after, on_event, on_end = (_bound(self.hooks, n) for n in HOOK_NAMES)
        self._on_start, self._before, self._after = on_start, before, after
        self._on_event, self._on_end = on_event, on_end

    @property
    def running(self) -> bool:
        """Started and not yet ended."""
        return self._started and self.outcome is None

    def start(self) -> bool:
        if self._started:
            raise RuntimeError("the episode run has already started")
        self._started = True
        episode = self.episode
        episode.start()
        for fn in self._on_start:
            fn(episode)
        # bound once, after on_start (as the loop always did): step() is the grid's hot path
        self._drain, self._tick = episode.drain_events, episode.tick
        self._decide = episode.termination
        _dispatch(episode, self._drain(), self._on_event)
        return self._go_on(self._decide())

    def step(self) -> bool:
        """Run one tick; False once the run has ended (then ``outcome`` is set)."""
        if self.outcome is not None or not self._started:
            raise RuntimeError("step() on an episode run that is not running")
        episode, tick = self.episode, self.tick
        for fn in self._before:
            fn(episode, tick)
        tick += 1
        self.tick = tick
        self._tick(tick)
        events = self._drain()
        if events:
            _dispatch(episode, events, self._on_event)
        for fn in self._after:
            fn(episode, tick)
        return self._go_on(self._decide())

    def _go_on(self, termination: Termination | None) -> bool:
        if termination is None:
            if self.tick < self.max_ticks:
                return True
            termination = Termination.MAX_TICKS
        self.termination = termination
        self.outcome = outcome = Outcome(termination, self.tick)
        for fn in self._on_end:
            fn(self.episode, outcome)
        return False


def run_episode(episode: Episode, hooks: Iterable[Hook] = (), max_ticks: int = 10**9) -> Outcome:
    """Run ``episode`` until its mission terminates or ``max_ticks`` ticks have run."""
    run = EpisodeRun(episode, hooks, max_ticks)
    going = run.start()
    step = run.step
    while going:
        going = step()
    assert run.outcome is not None
    return run.outcome


def _dispatch(episode: Episode, events: list[Event], on_event: list) -> None:
    for event in events:
        for fn in on_event:
            fn(episode, event)
