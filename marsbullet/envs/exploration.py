"""PettingZoo environment of the exploration mission: the policy picks frontier goals.

The env steps the run command's own episode (:func:`marsbullet.missions.exploration.prepare`,
:class:`marsbullet.episode.EpisodeRun`) with the brain's trips ordered by the policy
(``ExplorationConfig.goals="policy"``); planning, sensing, the transfer protocols and the body
are the brain's and the body's, so records, traces, faults and videos work as for a run command.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any, ClassVar

import numpy as np
from gymnasium import spaces
from pettingzoo import ParallelEnv

from marsbullet.brain.exploration.mission import Mode, Order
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
from marsbullet.episode import Hook, Termination
from marsbullet.missions import exploration

CHANNELS = ("known", "obstacle", "others", "data")
N_STATE = 12  # own state features before the per-target ones
TARGET_FEATURES = 4  # per target: dx, dy, moves, valid
NO_TARGETS = np.zeros((0, 2), np.int64)


class _Contacts(Hook):
    """Where each robot last knew the others to be: the start, then at every exchange."""

    def __init__(self, n: int) -> None:
        self.seen = np.full((n, n), -1, dtype=np.int64)

    def on_start(self, episode: Any) -> None:
        self.seen[:] = episode.body.position(-1)  # everyone starts at the landing site

    def on_event(self, episode: Any, event: Any) -> None:
        if event.kind == "exchange" and event.partner is not None and event.partner >= 0:
            a, b = event.robot, event.partner
            self.seen[a, b] = episode.body.position(b)
            self.seen[b, a] = episode.body.position(a)


class ExplorationEnv(DriverMethods, ParallelEnv):
    """Communication-constrained exploration, one agent per rover (``rover_0`` ...).

    **Step.** One env step carries out the agents' actions and runs the episode tick by tick
    until some agent needs a new goal (it is exploring with no plan left), ``decision_interval``
    ticks have run (None: no limit), or the episode ends. ``infos[agent]["ticks"]`` says how
    many ticks the step ran.

    **Action** ``Discrete(targets + 3)``: ``i < targets`` — a trip to frontier target ``i``
    (target 0: the nearest frontier cell, ties broken by the rover's own stream as the brain
    does; the others: the next nearest, each ``spread`` cells from those before); ``targets`` —
    keep the current plan (none: the brain's own frontier choice); ``targets + 1`` — go to the
    base station (base strategy); ``targets + 2`` — request a meeting (rendezvous strategy).
    The trips are planned by the brain's planner and the transfers run the brain's protocol
    (partners may decline; thresholds still trigger transfers by themselves).

    **Observation** ``Dict``: ``map`` (4, 2r+1, 2r+1) float32 crop about the rover (r =
    ``view_radius``; outside the map counts as known obstacle): cells it knows, obstacles it
    knows, the others' last known positions (the start, then where they were at its last
    exchange with them), the data it holds (cell value / 4); ``state`` float32: x, y (0..1),
    the base station relative to it, mode one-hot (explore, to_base, to_meeting), new data /
    connection time, data only it holds / connection time, plan length / (W + H), tick /
    max_steps, has a plan; then per target dx / W, dy / H, moves / (W + H), valid;
    ``action_mask`` int8 (targets + 3,): 1 where the action is allowed now.

    **Reward** per agent per step: ``reward_cells`` x accessible cells it was first of the team
    to see + ``reward_data`` x data units only it held that it handed over in exchanges −
    ``move_cost`` x its moves.

    An agent left out of ``actions`` keeps its plan. On the physics body a tick is several
    control periods: a rover whose trip ends within a tick waits for the tick's end for its
    next goal (the brain, planning itself, would start the next trip at once).

    **Termination**: every agent when the mission completes (every accessible cell seen) or
    stalls; an agent alone when its rover is lost or stranded (it leaves ``agents``).
    **Truncation**: every agent at ``max_steps`` ticks.

    Keyword arguments: every field of :class:`marsbullet.missions.exploration.Params`
    (``body="grid" | "physics"``, ``robots``, ``strategy``, ...), and the env's own below;
    ``hooks`` serve every episode (pass fresh ones per reset if they keep state).
    """

    metadata: ClassVar[dict[str, Any]] = {
        "name": "marsbullet_exploration_v0",
        "render_modes": ["rgb_array"],
        "is_parallelizable": True,
    }

    def __init__(
        self,
        *,
        targets: int = 4,
        view_radius: int = 7,
        spread: int = 4,
        decision_interval: int | None = None,
        reward_cells: float = 1.0,
        reward_data: float = 0.1,
        move_cost: float = 0.5,
        hooks: Sequence[Hook] = (),
        render_mode: str | None = None,
        render_size: tuple[int, int] = (640, 480),
        **params: Any,
    ) -> None:
        self.params = exploration.Params(**params)
        # checked here, each named: past this point a bad value fails deep in a library
        targets = env_int("targets", targets, 1, 64)
        side = max(self.params.size) if self.params.size else 2000
        view_radius = env_int("view_radius", view_radius, 1, side)  # a crop beyond the map: no
        spread = env_int("spread", spread, 1, side)
        if decision_interval is not None:
            decision_interval = env_int("decision_interval", decision_interval)
        reward_cells = env_float("reward_cells", reward_cells)
        reward_data = env_float("reward_data", reward_data)
        move_cost = env_float("move_cost", move_cost)
        hooks = env_hooks(hooks)
        render_mode, render_size = env_render(render_mode, render_size)
        self.n_targets, self.view_radius, self.spread = targets, view_radius, spread
        self.reach = 2 * view_radius  # targets lie within this many moves past the nearest
        self.decision_interval = decision_interval
        self.weights = (reward_cells, reward_data, move_cost)
        self.extra_hooks = list(hooks)
        self.render_mode, self.render_size = render_mode, render_size
        self.possible_agents = agent_names(self.params.robots)
        self.agents: list[str] = []
        self._index = {a: k for k, a in enumerate(self.possible_agents)}
        self.KEEP, self.BASE, self.MEETING = targets, targets + 1, targets + 2
        s = 2 * view_radius + 1
        self._n_state = n_state = N_STATE + TARGET_FEATURES * targets
        obs_space = spaces.Dict(
            {
                "map": spaces.Box(0.0, 1.0, (len(CHANNELS), s, s), np.float32),
                "state": spaces.Box(-1.0, 10.0, (n_state,), np.float32),
                "action_mask": spaces.Box(0, 1, (targets + 3,), np.int8),
            }
        )
        # one space object per agent, the same every call (PettingZoo asks for that)
        self._obs_spaces = {a: obs_space for a in self.possible_agents}
        self._act_spaces = {a: spaces.Discrete(targets + 3) for a in self.possible_agents}
        self._driver: EpisodeDriver | None = None
        self._seed: int | None = None

    # ------------------------------------------------------------------ spaces
    def observation_space(self, agent: str) -> spaces.Space:
        return self._obs_spaces[agent]

    def action_space(self, agent: str) -> spaces.Space:
        return self._act_spaces[agent]

    def action_meaning(self, action: int) -> str:
        if action < self.n_targets:
            return f"frontier target {action}"
        return {self.KEEP: "keep plan", self.BASE: "go to base", self.MEETING: "request meeting"}[
            action
        ]

    # ------------------------------------------------------------------ episode
    def reset(
        self, seed: int | None = None, options: dict | None = None
    ) -> tuple[dict[str, dict], dict[str, dict]]:
        self.close()
        self._seed = next_seed(seed, self._seed)
        n = self.params.robots
        self._contacts = _Contacts(n)
        prepared = exploration.prepare(
            self.params, self._seed, [self._contacts, *self.extra_hooks], goals="policy"
        )
        self._driver = driver = EpisodeDriver(prepared, self.render_mode == "rgb_array")
        ep = driver.episode
        self.brain, self.body = ep.brain, ep.body
        self.shape = self.brain.shape
        self.agents = list(self.possible_agents)
        self._targets: dict[int, np.ndarray] = {}
        self._masks: dict[int, np.ndarray] = {}
        base = self.body.position(-1)
        self._base = (base % self.shape[1], base // self.shape[1])
        self._ct = max(self.params.connection_time, 1.0)
        self._counters = [self.brain.counters_of(k) for k in range(n)]
        self._ticks = 0
        going = driver.start()
        if going and not self._someone_decides():
            going = self._run_ticks()
        self._per_step()
        obs = {a: self._observe(self._index[a]) for a in self.agents}
        return obs, {a: self._info(a) for a in self.agents}

    def step(self, actions: dict[str, Any]) -> tuple[dict, dict, dict, dict, dict]:
        driver = self._driver
        if driver is None or not self.agents:
            raise ActionError("step() before reset() or after the episode ended")
        brain = self.brain
        orders = []
        for agent, action in check_actions(actions).items():
            k = self._index.get(agent, -1)
            mask = self._mask(k) if agent in self.agents else None
            a = check_action(agent, action, self.agents, mask, self.action_meaning)
            orders.append((k, a))
        for k, a in orders:
            if brain.mode(k) is not Mode.EXPLORE:
                continue  # only "keep" is allowed (checked): the protocol drives it
            if a < self.n_targets:
                if a == 0:
                    brain.order(k, Order.NEAREST)
                else:
                    brain.order(k, Order.GOAL, int(self._targets[k][a, 0]))
            elif a == self.KEEP:
                if not brain.has_plan(k):
                    brain.order(k, Order.OWN)
            elif a == self.BASE:
                brain.order(k, Order.BASE)
            else:
                brain.order(k, Order.MEETING)
        self._run_ticks()
        return self._result()

    def _run_ticks(self) -> bool:
        """Ticks until an agent needs a goal, the decision interval is up, or the end."""
        driver, limit = self._driver, self.decision_interval
        assert driver is not None
        self._ticks = 0
        while True:
            going = driver.step()
            self._ticks += 1
            self._targets, self._masks = {}, {}  # those of the last state are stale
            if not going:
                return False
            if self._someone_decides() or (limit is not None and self._ticks >= limit):
                return True

    def _someone_decides(self) -> bool:
        brain = self.brain
        for k in brain.active_robots():
            if brain.mode(k) is Mode.EXPLORE and not brain.has_plan(k):
                if len(self._targets_of(k)):
                    return True
        return False

    def _targets_of(self, k: int) -> np.ndarray:
        """Agent k's frontier targets now: only an agent that needs a goal gets them (a rover
        on a trip keeps it or turns to a transfer; one BFS per decision keeps steps cheap)."""
        got = self._targets.get(k)
        if got is None:
            brain = self.brain
            if brain.mode(k) is Mode.EXPLORE and not brain.has_plan(k):
                got = brain.frontier_targets(
                    k, self.body.position(k), self.n_targets, self.spread, self.reach
                )
            else:
                got = NO_TARGETS
            self._targets[k] = got
        return got

    def _result(self) -> tuple[dict, dict, dict, dict, dict]:
        driver, brain = self._driver, self.brain
        assert driver is not None
        over = driver.loop.outcome
        wc, wd, wm = self.weights
        obs, rew, term, trunc, info = {}, {}, {}, {}, {}
        gone = []
        self._per_step()
        for agent in self.agents:
            k = self._index[agent]
            moves, cells, data = brain.counters_of(k)
            m0, c0, d0 = self._counters[k]
            self._counters[k] = (moves, cells, data)
            rew[agent] = float(wc * (cells - c0) + wd * (data - d0) - wm * (moves - m0))
            out = brain.mode(k) in (Mode.LOST, Mode.STRANDED)
            term[agent] = out or (over is not None and over.termination != Termination.MAX_TICKS)
            trunc[agent] = over is not None and over.termination == Termination.MAX_TICKS
            obs[agent] = self._observe(k)
            info[agent] = self._info(agent)
            if term[agent] or trunc[agent]:
                gone.append(agent)
        self.agents = [a for a in self.agents if a not in gone]
        return obs, rew, term, trunc, info

    def _per_step(self) -> None:
        """What every agent's observation shares, once per env step."""
        loop = self._driver.loop if self._driver else None
        self._unique = self.brain.unique_data().tolist()
        self._time = 0.0 if loop is None else min(1.0, loop.tick / self.params.max_steps)

    def _info(self, agent: str) -> dict[str, Any]:
        k = self._index[agent]
        loop = self._driver.loop if self._driver else None
        return {
            "tick": 0 if loop is None else loop.tick,
            "ticks": self._ticks,
            "mode": self.brain.mode(k).value,
            "needs_goal": self.brain.mode(k) is Mode.EXPLORE and not self.brain.has_plan(k),
        }

    # ------------------------------------------------------------------ observation
    def _mask(self, k: int) -> np.ndarray:
        mask = self._masks.get(k)
        if mask is not None:
            return mask
        brain, p = self.brain, self.params
        mask = np.zeros(self.n_targets + 3, dtype=np.int8)
        mask[self.KEEP] = 1
        if brain.mode(k) is Mode.EXPLORE:
            mask[: len(self._targets_of(k))] = 1
            mask[self.BASE] = p.strategy == "base"
            mask[self.MEETING] = (
                p.strategy == "rendezvous" and p.robots > 1 and brain.can_request(k)
            )
        self._masks[k] = mask
        return mask

    def _observe(self, k: int) -> dict[str, np.ndarray]:
        brain = self.brain
        h, w = self.shape
        r = self.view_radius
        here = self.body.position(k)
        x, y = here % w, here // w
        crop = np.zeros((len(CHANNELS), 2 * r + 1, 2 * r + 1), np.float32)
        brain.local_view(k, x, y, r, crop)
        for j, cell in enumerate(self._contacts.seen[k].tolist()):
            ox, oy = cell % w - x + r, cell // w - y + r
            if j != k and 0 <= ox <= 2 * r and 0 <= oy <= 2 * r and not brain.is_lost(j):
                crop[2, oy, ox] = 1.0
        mode = brain.mode(k)
        ct = self._ct
        values = [
            x / max(1, w - 1),
            y / max(1, h - 1),
            (self._base[0] - x) / w,
            (self._base[1] - y) / h,
            mode is Mode.EXPLORE,
            mode is Mode.TO_BASE,
            mode is Mode.TO_MEETING,
            min(10.0, brain.new_data(k) / ct),
            min(10.0, self._unique[k] / ct),
            min(10.0, brain.plan_length(k) / (w + h)),
            self._time,
            brain.has_plan(k),
        ]
        for cell, m in self._targets_of(k).tolist():
            values += ((cell % w - x) / w, (cell // w - y) / h, min(10.0, m / (w + h)), 1.0)
        state = np.zeros(self._n_state, np.float32)
        state[: len(values)] = values
        return {"map": crop, "state": state, "action_mask": self._mask(k)}


def parallel_env(**kwargs: Any) -> ExplorationEnv:
    """PettingZoo-style constructor: ``parallel_env(robots=3, strategy="base", ...)``."""
    return ExplorationEnv(**kwargs)
