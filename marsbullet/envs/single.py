"""A Gymnasium ``Env`` of either mission with one rover (one-rover work, single-agent learners)."""

from __future__ import annotations

from typing import Any, ClassVar, Literal

import gymnasium as gym

from marsbullet.envs.anomaly import AnomalyEnv
from marsbullet.envs.exploration import ExplorationEnv


class SingleRoverEnv(gym.Env):
    """The mission's ``ParallelEnv`` with ``robots=1``, seen as a Gymnasium ``Env``.

    Observation, action, reward and termination are those of :class:`ExplorationEnv` or
    :class:`AnomalyEnv` for their one agent ``rover_0``; ``info`` is that agent's info. The
    other keyword arguments go to the environment (``body``, ``map``, ``strategy``, ...).
    """

    metadata: ClassVar[dict[str, Any]] = {"render_modes": ["rgb_array"]}

    def __init__(
        self,
        mission: Literal["exploration", "anomaly"] = "exploration",
        render_mode: str | None = None,
        **kwargs: Any,
    ) -> None:
        if kwargs.get("robots", 1) != 1:
            raise ValueError(f"SingleRoverEnv has one rover, got robots={kwargs['robots']}")
        kwargs["robots"] = 1
        cls = {"exploration": ExplorationEnv, "anomaly": AnomalyEnv}.get(mission)
        if cls is None:
            raise ValueError(f"mission must be 'exploration' or 'anomaly', got {mission!r}")
        self.env = cls(render_mode=render_mode, **kwargs)
        self.agent = self.env.possible_agents[0]
        self.observation_space = self.env.observation_space(self.agent)
        self.action_space = self.env.action_space(self.agent)
        self.render_mode = render_mode

    def reset(
        self, *, seed: int | None = None, options: dict | None = None
    ) -> tuple[dict, dict[str, Any]]:
        super().reset(seed=seed)
        obs, infos = self.env.reset(seed=seed, options=options)
        return obs[self.agent], infos[self.agent]

    def step(self, action: Any) -> tuple[dict, float, bool, bool, dict[str, Any]]:
        obs, rew, term, trunc, info = self.env.step({self.agent: action})
        a = self.agent
        return obs[a], rew[a], term[a], trunc[a], info[a]

    def record(self) -> dict[str, Any]:
        return self.env.record()

    def render(self) -> Any:
        return self.env.render()

    def close(self) -> None:
        self.env.close()
