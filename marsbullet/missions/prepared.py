"""A run wired but not yet run: what a run command's ``run`` and the learning environments share.

``prepare(params, seed, hooks)`` in each mission module builds terrain, brain, body and hooks;
``run`` steps the result through :func:`marsbullet.episode.run_episode`, a learning environment
(:mod:`marsbullet.envs`) steps it through the same :class:`~marsbullet.episode.EpisodeRun`, and
both turn it into the same run record with :meth:`PreparedRun.record`.
"""

from __future__ import annotations

from collections.abc import Callable
from contextlib import ExitStack
from dataclasses import dataclass, field
from typing import Any

from marsbullet.episode import EpisodeRun, Hook, Outcome


@dataclass
class PreparedRun:
    """One run's episode, its hooks (recorder and event log first) and how to end it."""

    episode: Any
    hooks: list[Hook]
    max_ticks: int
    recorder: Hook
    _record: Callable[[Outcome], dict[str, Any]]
    resources: ExitStack = field(default_factory=ExitStack)  # the physics world, if any

    def loop(self) -> EpisodeRun:
        """The episode loop over this run (not started)."""
        return EpisodeRun(self.episode, self.hooks, self.max_ticks)

    def record(self, outcome: Outcome) -> dict[str, Any]:
        """The run record; call before :meth:`close` (physics figures come from the world)."""
        return self._record(outcome)

    def close(self) -> None:
        """Release what the body holds (the PyBullet client); safe to call twice."""
        self.resources.close()

    def __enter__(self) -> PreparedRun:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()


def run_prepared(prepared: PreparedRun) -> dict[str, Any]:
    """Run ``prepared`` to its end with the one loop and return its record."""
    from marsbullet.episode import run_episode

    with prepared:
        outcome = run_episode(prepared.episode, prepared.hooks, prepared.max_ticks)
        return prepared.record(outcome)
