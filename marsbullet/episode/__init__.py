"""The one episode loop every mission runs on every body, and the hooks that observe it.

* :func:`run_episode` — before-tick → the episode's tick → events → after-tick, termination
  decided once, on-end (:mod:`marsbullet.episode.loop`);
* :class:`EpisodeRun` — the same loop one tick at a time (the learning environments step it);
* :class:`Hook` — observers (recorders, trace writers, fault schedules) plug in at named points;
* :class:`ExplorationEpisode`, :class:`AnomalyEpisode` — the call order between a mission's
  brain and a body implementing the mission's body protocol, written once.

This layer imports the brain and the protocols the brain declares, never a body.
"""

from marsbullet.episode.loop import (
    HOOK_NAMES,
    Episode,
    EpisodeRun,
    Hook,
    Outcome,
    Termination,
    run_episode,
)

__all__ = ["HOOK_NAMES", "Episode", "EpisodeRun", "Hook", "Outcome", "Termination", "run_episode"]
