"""Policies for the exploration env that need no learning library, and a run command that
plays one: so a policy is evaluated through the sweep runner like any run.

* ``nearest`` — frontier target 0 whenever a goal is needed, else keep: the brain's own run;
* ``random`` — a uniformly random allowed action at every step (the learning baseline);
* :class:`LinearPolicy` — eight weights: a linear score over each frontier target's features,
  and a linear threshold for requesting a transfer early (experiments/learning trains it).

The run command (``explore-policy``; register it with
``MARSBULLET_RUN_COMMANDS=explore-policy=marsbullet.envs.policies``) takes every ``explore``
parameter plus ``policy`` and ``policy_seed``, and returns the ``explore`` record with them.
"""

from __future__ import annotations

import json
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np
from pydantic import Field

from marsbullet.core.errors import InputError
from marsbullet.core.seeding import Streams
from marsbullet.envs.exploration import N_STATE, TARGET_FEATURES, ExplorationEnv
from marsbullet.episode import Hook
from marsbullet.missions import exploration

# state features (ExplorationEnv's docstring): indices used here
_BASE_DX, _BASE_DY, _EXPLORE, _NEW, _UNIQUE, _HAS_PLAN = 2, 3, 4, 7, 8, 11

TARGET_WEIGHTS = ("moves", "target_to_base", "away_from_base", "rank")
TRANSFER_WEIGHTS = ("bias", "new_data", "unique_data", "distance_to_base")


def _needs_goal(o: dict) -> bool:
    s = o["state"]
    return bool(s[_EXPLORE] and not s[_HAS_PLAN] and o["action_mask"][0])


def nearest_actions(env: ExplorationEnv, obs: dict[str, dict]) -> dict[str, int]:
    """Frontier target 0 for an agent that needs a goal, keep the plan otherwise."""
    return {a: 0 if _needs_goal(obs[a]) else env.KEEP for a in env.agents}


def random_actions(
    env: ExplorationEnv, obs: dict[str, dict], rng: np.random.Generator
) -> dict[str, int]:
    """A uniformly random allowed action for every agent."""
    return {a: int(rng.choice(np.flatnonzero(obs[a]["action_mask"]))) for a in env.agents}


class LinearPolicy:
    """Eight weights over the observation's ``state`` (no map crop: small enough for CMA-ES).

    An agent that needs a goal takes the valid frontier target with the highest score
    ``w_t · (moves, target's distance to the base, step away from the base, rank)``. An agent
    on a trip keeps it, unless ``w_x · (1, new data, data only it holds, distance to the
    base) > 0`` and a transfer (meeting request or trip to the base, whichever the strategy
    allows) is: then it asks for that. Distances are in the observation's units (map widths).
    """

    n_params = len(TARGET_WEIGHTS) + len(TRANSFER_WEIGHTS)

    def __init__(self, weights: Sequence[float]) -> None:
        w = np.asarray(weights, dtype=float)
        if w.shape != (self.n_params,) or not np.all(np.isfinite(w)):
            raise ValueError(f"a LinearPolicy has {self.n_params} finite weights, got {w.shape}")
        self.weights = w
        self.w_target, self.w_transfer = w[: len(TARGET_WEIGHTS)], w[len(TARGET_WEIGHTS) :]

    def act(self, env: ExplorationEnv, obs: dict[str, dict]) -> dict[str, int]:
        return {a: self.action(env, obs[a]) for a in env.agents}

    def action(self, env: ExplorationEnv, o: dict) -> int:
        s, mask = o["state"], o["action_mask"]
        bdx, bdy = float(s[_BASE_DX]), float(s[_BASE_DY])
        if _needs_goal(o):
            best, score = 0, -np.inf
            for i in range(env.n_targets):
                if not mask[i]:
                    continue
                j = N_STATE + TARGET_FEATURES * i
                dx, dy, moves = float(s[j]), float(s[j + 1]), float(s[j + 2])
                f = (moves, np.hypot(bdx - dx, bdy - dy), -(dx * bdx + dy * bdy), i / env.n_targets)
                v = float(np.dot(self.w_target, f))
                if v > score:
                    best, score = i, v
            return best
        transfer = env.MEETING if mask[env.MEETING] else env.BASE if mask[env.BASE] else -1
        if transfer >= 0:
            g = (1.0, float(s[_NEW]), float(s[_UNIQUE]), float(np.hypot(bdx, bdy)))
            if float(np.dot(self.w_transfer, g)) > 0:
                return transfer
        return env.KEEP

    def to_json(self) -> dict[str, Any]:
        return {
            "kind": "linear",
            "target_weights": dict(zip(TARGET_WEIGHTS, self.w_target.tolist(), strict=True)),
            "transfer_weights": dict(zip(TRANSFER_WEIGHTS, self.w_transfer.tolist(), strict=True)),
        }

    @classmethod
    def from_json(cls, data: dict[str, Any]) -> LinearPolicy:
        t, x = data["target_weights"], data["transfer_weights"]
        return cls([*(t[k] for k in TARGET_WEIGHTS), *(x[k] for k in TRANSFER_WEIGHTS)])

    @classmethod
    def load(cls, path: str | Path) -> LinearPolicy:
        data = json.loads(Path(path).read_text(encoding="utf-8"))
        return cls.from_json(data.get("policy", data))


def play(env: ExplorationEnv, seed: int, policy: Any, rng: np.random.Generator) -> float:
    """One episode of ``policy`` ("nearest", "random" or a LinearPolicy); the team's return."""
    obs, _ = env.reset(seed=seed)
    total = 0.0
    while env.agents:
        if policy == "nearest":
            actions = nearest_actions(env, obs)
        elif policy == "random":
            actions = random_actions(env, obs, rng)
        else:
            actions = policy.act(env, obs)
        obs, rew, *_ = env.step(actions)
        total += sum(rew.values())
    return total


# ---------------------------------------------------------------------- the run command


class Params(exploration.Params):
    """The ``explore`` parameters, and the policy that picks the goals."""

    policy: str = Field(
        "nearest",
        description="nearest (the brain's choice) | random (uniform over allowed actions) | "
        "path to a LinearPolicy JSON (experiments/learning/output/policy_seed1.json)",
    )
    policy_seed: int = Field(0, ge=0, description="stream of the random policy")


def _policy(params: Params) -> Any:
    if params.policy in ("nearest", "random"):
        return params.policy
    try:
        return LinearPolicy.load(params.policy)
    except (OSError, KeyError, ValueError) as exc:
        raise InputError("policy", f"cannot load {params.policy!r}: {exc}") from None


def check(params: Params, maps: Any = None) -> None:
    _policy(params)
    exploration.check(exploration.Params(**_explore_fields(params)), maps)


def _explore_fields(params: Params) -> dict[str, Any]:
    return {k: getattr(params, k) for k in exploration.Params.model_fields}


def run(params: Params, seed: int, hooks: Sequence[Hook] = ()) -> dict[str, Any]:
    policy = _policy(params)
    env = ExplorationEnv(hooks=hooks, **_explore_fields(params))
    rng = Streams(seed).rng("env_policy", params.policy_seed)
    try:
        ret = play(env, seed, policy, rng)
        record = dict(env.record())
    finally:
        env.close()
    record["command"] = "explore-policy"
    record["params"] = params.model_dump(mode="json")
    record["policy"] = params.policy
    record["env_return"] = round(ret, 6)
    return record


summary = exploration.summary
