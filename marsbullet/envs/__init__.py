"""Learning environments: PettingZoo ``ParallelEnv``s of both missions on both bodies.

* :class:`ExplorationEnv` — the policy picks frontier goals, base and meeting requests; the
  brain plans, senses and runs the transfer protocol;
* :class:`AnomalyEnv` — the policy picks each rover's neighbour move; the team estimates;
* :class:`SingleRoverEnv` — a Gymnasium ``Env`` of either with one rover.

Each steps the mission's own episode through the one episode loop
(:class:`marsbullet.episode.EpisodeRun`), so hooks (records, traces, faults) work unchanged.
Needs the ``envs`` extra (``pip install 'marsbullet[envs]'``): PettingZoo and Gymnasium.
See docs/learning.md.
"""

from marsbullet.envs._common import ActionError
from marsbullet.envs.anomaly import AnomalyEnv
from marsbullet.envs.exploration import ExplorationEnv
from marsbullet.envs.single import SingleRoverEnv

__all__ = ["ActionError", "AnomalyEnv", "ExplorationEnv", "SingleRoverEnv"]
