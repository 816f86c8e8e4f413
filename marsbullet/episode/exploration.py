"""The exploration mission's tick: the call order between the brain and any body.

Written once for every body implementing
:class:`~marsbullet.brain.exploration.body.ExplorationBody`::

    start:  body.start(); every robot senses from its start cell
    tick:   repeat body.substeps_per_tick times:
                every robot still in the mission gets its plan:  body.command(k, brain.path(k, ..))
                the body acts:                                   body.advance() -> reports
                each report goes to the brain:                   entered | blocked | yielded | lost
            brain.communicate(tick, episode.links)               # exchanges, thresholds, requests
            robots the brain found stranded stop:                 body.halt(k)
"""

from __future__ import annotations

from typing import Any

from marsbullet.brain.exploration import recorder as metrics
from marsbullet.brain.exploration.body import ExplorationBody, LinkOracle, Report
from marsbullet.brain.exploration.mission import ExplorationBrain
from marsbullet.episode.loop import Hook, Outcome, Termination

ENTERED = Report.ENTERED


class ExplorationEpisode:
    """One exploration run: ``brain`` deciding, ``body`` acting."""

    mission = "explore"

    def __init__(self, brain: ExplorationBrain, body: ExplorationBody, terrain=None) -> None:
        if body.n_robots != brain.n_robots:
            raise ValueError(f"body has {body.n_robots} robots, brain {brain.n_robots}")
        self.brain = brain
        self.body = body
        self.terrain = terrain  # the TerrainMap, for hooks that draw it (traces); optional
        # What the brain's communicate() queries: the body, or a wrapper a hook installs at
        # on_start (fault schedules: dropouts, base-station outages).
        self.links: LinkOracle = body
        self.drain_events = brain.drain_events  # the brain's own queue (bound: called every tick)

    def start(self) -> None:
        self.body.start()
        for k in range(self.brain.n_robots):
            self.brain.sense(k, self.body.sensed(k))

    def tick(self, tick: int) -> None:
        brain, body = self.brain, self.body
        command, plan, position = body.command, brain.path, body.position  # hot path: bound once
        brain.begin_tick(tick)
        if brain.has_orders:  # a policy's (marsbullet.envs); never in a run command
            brain.carry_out_orders(self.links)
        for _ in range(body.substeps_per_tick):
            for k in brain.active_robots():
                command(k, plan(k, position(k)))
            for kind, k, cell in body.advance():
                if kind is ENTERED:
                    brain.entered(k, cell, body.sensed(k))
                elif kind is Report.BLOCKED:
                    brain.blocked(k, body.position(k))
                elif kind is Report.YIELDED:
                    brain.yielded(k, cell, body.position(k))
                elif kind is Report.LOST:
                    brain.lost(k)
                    body.halt(k)
        brain.communicate(tick, self.links)
        for k in brain.take_halted():  # stranded rovers (rare)
            body.halt(k)

    def lose(self, k: int) -> None:
        """Take robot ``k`` out of the mission now (fault injection)."""
        self.brain.lost(k)
        self.body.halt(k)

    def termination(self) -> Termination | None:
        if self.brain.done:
            return Termination.COMPLETED
        if self.brain.stalled:
            return Termination.STALLED
        return None


class ExplorationRecorder(Hook):
    """Samples unique data, the base's data and coverage (accessible cells seen) every
    ``every`` ticks and at the end; the final metrics come from the brain
    (:mod:`marsbullet.brain.exploration.recorder`)."""

    def __init__(self, every: int = 10) -> None:
        self.every = every
        self.ticks: list[int] = []
        self.unique: list[float] = []
        self.base: list[int] = []
        self.max_unique: list[int] = []
        self.accessible_seen: list[int] = []
        self.outcome: Outcome | None = None

    def _sample(self, episode: ExplorationEpisode, tick: int) -> None:
        mean, base, peak, seen = metrics.sample(episode.brain)
        self.ticks.append(tick)
        self.unique.append(mean)
        self.base.append(base)
        self.max_unique.append(peak)
        self.accessible_seen.append(seen)

    def before_tick(self, episode: ExplorationEpisode, tick: int) -> None:
        if tick % self.every == 0:
            self._sample(episode, tick)

    def on_end(self, episode: ExplorationEpisode, outcome: Outcome) -> None:
        self._sample(episode, outcome.ticks)
        self.outcome = outcome

    def record(self, episode: ExplorationEpisode) -> dict[str, Any]:
        """Metrics at the top level (today's keys), the sampled series under ``series``."""
        assert self.outcome is not None, "record() before the episode ended"
        out = metrics.metrics(episode.brain, self.outcome.ticks)
        out["termination"] = self.outcome.termination.value
        out["record_every"] = self.every
        out["mean_unique_data"] = self.unique
        out["base_data"] = self.base
        out["series"] = {
            "tick": self.ticks,
            "max_unique_data": self.max_unique,
            "accessible_seen": self.accessible_seen,
        }
        return out
