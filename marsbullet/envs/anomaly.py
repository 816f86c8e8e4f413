"""PettingZoo environment of the anomaly mission: the policy picks each rover's move.

The env steps the run command's own episode (:func:`marsbullet.missions.anomaly.prepare`,
:class:`marsbullet.episode.EpisodeRun`) with the moves ordered by the policy instead of the
gradient-following policy; readings, sharing and the estimator stay the team's.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import Any, ClassVar

import numpy as np
from gymnasium import spaces
from pettingzoo import ParallelEnv

from marsbullet.brain.anomaly import NEIGHBOURS
from marsbullet.envs._common import (
    ActionError,
    DriverMethods,
    EpisodeDriver,
    agent_names,
    check_action,
    check_actions,
    env_float,
    env_hooks,
    env_int,
    env_render,
    next_seed,
)
from marsbullet.episode import Hook
from marsbullet.missions import anomaly

N_STATE = 9
READING_FEATURES = 4  # dx, dy, value, valid


class AnomalyEnv(DriverMethods, ParallelEnv):
    """Dust-devil characterisation, one agent per rover (``rover_0`` ...); a step is a tick.

    **Action** ``Discrete(8)``: the neighbour move ``NEIGHBOURS[a]`` (E, NE, N, NW, W, SW, S,
    SE as offsets), masked by the moves the body allows (the map's edge, impassable cells).

    **Observation** ``Dict``: ``own`` (readings, 4) float32 — the rover's last ``readings``
    field-mill readings, oldest first: dx, dy to the rover [m] / ``scale``, value / ``cap``,
    valid; ``team`` (readings, 4) — the same for the last readings of the others, pooled by
    time (zeros without ``share``: the rover does not hear them); ``state`` float32: x, y
    (0..1), its gradient estimate's direction (unit x, y) and whether it has one, its own
    prediction relative to it (dx, dy / map diagonal) and whether it has one, step / steps;
    ``action_mask`` int8 (8,).

    **Reward** (every agent the same): the reduction in the team's distance error this step,
    in cells (error before − error after; with no team prediction the error counts as the
    map's diagonal), so an episode's return is (diagonal − final error) / cell size.

    An agent left out of ``actions`` moves by the team's own gradient-following policy.

    **Termination**: every agent after ``steps`` steps (the mission's length). No truncation.

    Keyword arguments: every field of :class:`marsbullet.missions.anomaly.Params`
    (``body="grid" | "physics"``, ``robots``, ``share``, ...), and the env's own below.
    """

    metadata: ClassVar[dict[str, Any]] = {
        "name": "marsbullet_anomaly_v0",
        "render_modes": ["rgb_array"],
        "is_parallelizable": True,
    }

    def __init__(
        self,
        *,
        readings: int = 8,
        scale: float = 10.0,
        hooks: Sequence[Hook] = (),
        render_mode: str | None = None,
        render_size: tuple[int, int] = (640, 480),
        **params: Any,
    ) -> None:
        self.params = anomaly.Params(**params)
        readings = env_int("readings", readings, 1, 4096)
        scale = env_float("scale", scale, positive=True)
        hooks = env_hooks(hooks)
        render_mode, render_size = env_render(render_mode, render_size)
        self.n_readings, self.scale = readings, scale
        self.extra_hooks = list(hooks)
        self.render_mode, self.render_size = render_mode, render_size
        self.possible_agents = agent_names(self.params.robots)
        self.agents: list[str] = []
        self._index = {a: k for k, a in enumerate(self.possible_agents)}
        big = 1e6  # readings are scaled, but a devil's core can be far above the cap
        obs_space = spaces.Dict(
            {
                "own": spaces.Box(-big, big, (readings, READING_FEATURES), np.float32),
                "team": spaces.Box(-big, big, (readings, READING_FEATURES), np.float32),
                "state": spaces.Box(-2.0, 2.0, (N_STATE,), np.float32),
                "action_mask": spaces.Box(0, 1, (len(NEIGHBOURS),), np.int8),
            }
        )
        self._obs_spaces = {a: obs_space for a in self.possible_agents}
        self._act_spaces = {a: spaces.Discrete(len(NEIGHBOURS)) for a in self.possible_agents}
        self._driver: EpisodeDriver | None = None
        self._seed: int | None = None

    def observation_space(self, agent: str) -> spaces.Space:
        return self._obs_spaces[agent]

    def action_space(self, agent: str) -> spaces.Space:
        return self._act_spaces[agent]

    @staticmethod
    def action_meaning(action: int) -> str:
        return f"move {NEIGHBOURS[action]}"

    def reset(
        self, seed: int | None = None, options: dict | None = None
    ) -> tuple[dict[str, dict], dict[str, dict]]:
        self.close()
        self._seed = next_seed(seed, self._seed)
        prepared = anomaly.prepare(self.params, self._seed, self.extra_hooks)
        self._driver = driver = EpisodeDriver(prepared, self.render_mode == "rgb_array")
        ep = driver.episode
        self.team, self.body = ep.team, ep.body
        self.cell_size = cs = self.params.cell_size
        # the map's size (a hazard map's replaces width x height)
        self.width_m, self.height_m = self.body.width * cs, self.body.height * cs
        self.diag = math.hypot(self.width_m, self.height_m)
        self.recorder = prepared.recorder
        self._error = self.diag
        self.agents = list(self.possible_agents)
        driver.start()
        return (
            {a: self._observe(self._index[a]) for a in self.agents},
            {a: self._info() for a in self.agents},
        )

    def step(self, actions: dict[str, Any]) -> tuple[dict, dict, dict, dict, dict]:
        driver = self._driver
        if driver is None or not self.agents:
            raise ActionError("step() before reset() or after the episode ended")
        orders = {}
        for agent, action in check_actions(actions).items():
            k = self._index.get(agent, -1)
            mask = self._mask(k) if agent in self.agents else None
            orders[k] = NEIGHBOURS[
                check_action(agent, action, self.agents, mask, self.action_meaning)
            ]
        driver.episode.orders = orders
        going = driver.step()
        err = self.recorder.scores["team_distance_error"][-1]
        err = self.diag if err is None else err
        reward = float((self._error - err) / self.cell_size)
        self._error = err
        obs = {a: self._observe(self._index[a]) for a in self.agents}
        rew = dict.fromkeys(self.agents, reward)
        term = dict.fromkeys(self.agents, not going)
        trunc = dict.fromkeys(self.agents, False)
        info = {a: self._info() for a in self.agents}
        if not going:
            self.agents = []
        return obs, rew, term, trunc, info

    def _info(self) -> dict[str, Any]:
        loop = self._driver.loop if self._driver else None
        err = self.recorder.scores["team_distance_error"]
        return {
            "tick": 0 if loop is None else loop.tick,
            "team_distance_error": err[-1] if err else None,
        }

    def _mask(self, k: int) -> np.ndarray:
        allowed = set(self.body.allowed_moves(k))
        return np.array([m in allowed for m in NEIGHBOURS], dtype=np.int8)

    def _readings(self, rows: np.ndarray, x: float, y: float) -> np.ndarray:
        out = np.zeros((self.n_readings, READING_FEATURES), np.float32)
        rows = rows[-self.n_readings :]
        if len(rows):
            n = len(rows)
            out[-n:, 0] = (rows[:, 0] - x) / self.scale
            out[-n:, 1] = (rows[:, 1] - y) / self.scale
            out[-n:, 2] = rows[:, 3] / self.params.cap
            out[-n:, 3] = 1.0
        return np.clip(out, -1e6, 1e6)

    def _observe(self, k: int) -> dict[str, np.ndarray]:
        team, body, p = self.team, self.body, self.params
        x, y = body.location(k)
        own = self._readings(team.recent_readings(k, self.n_readings), x, y)
        if p.share and p.robots > 1:
            pooled = np.concatenate(
                [team.recent_readings(j, self.n_readings) for j in range(p.robots) if j != k]
            )
            pooled = pooled[np.argsort(pooled[:, 2], kind="stable")]
            others = self._readings(pooled, x, y)
        else:
            others = np.zeros_like(own)
        state = np.zeros(N_STATE, np.float32)
        state[0] = x / self.width_m
        state[1] = y / self.height_m
        g = team.gradient(k, x, y)
        if g is not None and np.any(g != 0):
            state[2:4] = g / np.hypot(g[0], g[1])
            state[4] = 1.0
        preds = self._driver.episode.predictions if self._driver else []
        if k < len(preds) and preds[k].located:
            state[5] = np.clip((preds[k].x - x) / self.diag, -2, 2)
            state[6] = np.clip((preds[k].y - y) / self.diag, -2, 2)
            state[7] = 1.0
        loop = self._driver.loop if self._driver else None
        state[8] = 0.0 if loop is None else loop.tick / p.steps
        return {"own": own, "team": others, "state": state, "action_mask": self._mask(k)}


def parallel_env(**kwargs: Any) -> AnomalyEnv:
    """PettingZoo-style constructor: ``parallel_env(robots=3, share=True, ...)``."""
    return AnomalyEnv(**kwargs)


__all__ = ["AnomalyEnv", "parallel_env"]
