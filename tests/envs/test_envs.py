"""The learning environments: third-party API suites, determinism, the brain's own record
reproduced through the env, bad input, hooks unchanged (grid body; physics in test_physics)."""

from __future__ import annotations

import json

import gymnasium.utils.env_checker as checker
import numpy as np
import pytest
from pettingzoo.test import parallel_api_test

from marsbullet.envs import ActionError, AnomalyEnv, ExplorationEnv, SingleRoverEnv
from marsbullet.missions import anomaly, exploration
from marsbullet.video.trace import TraceWriter

SMALL = dict(map="random", size=(24, 24), robots=3, connection_time=40)
SMALL_ANOMALY = dict(robots=3, width=30, height=30, devil_margin=5.0, steps=25)


def nearest(env: ExplorationEnv, obs: dict) -> dict:
    """The scripted policy: frontier target 0 for an agent that needs a goal, else keep."""
    out = {}
    for agent in env.agents:
        needs = obs[agent]["action_mask"][0] and not env.brain.has_plan(env._index[agent])
        out[agent] = 0 if needs else env.KEEP
    return out


def random_masked(rng: np.random.Generator, agents: list[str], obs: dict) -> dict:
    return {a: int(rng.choice(np.flatnonzero(obs[a]["action_mask"]))) for a in agents}


def play(env, seed: int, policy, max_steps: int = 10_000) -> list:
    """(obs, rewards, terminations, truncations) of every step, as plain data."""
    obs, _ = env.reset(seed=seed)
    out = [_plain(obs)]
    for _ in range(max_steps):
        if not env.agents:
            break
        obs, rew, term, trunc, _info = env.step(policy(obs))
        out.append((_plain(obs), rew, term, trunc))
    return out


def _plain(obs: dict) -> dict:
    return {a: {k: v.tolist() for k, v in o.items()} for a, o in obs.items()}


@pytest.mark.parametrize(
    "make",
    [
        lambda: ExplorationEnv(**SMALL, strategy="rendezvous"),
        lambda: ExplorationEnv(**SMALL, strategy="base", decision_interval=5),
        lambda: AnomalyEnv(**SMALL_ANOMALY),
        lambda: AnomalyEnv(**SMALL_ANOMALY, share=False),
    ],
    ids=["explore-rendezvous", "explore-base", "anomaly-shared", "anomaly-not-shared"],
)
def test_pettingzoo_parallel_api_test_passes_on_the_grid_body(make):
    parallel_api_test(make(), num_cycles=300)


def test_spaces_are_the_same_object_every_call_and_match_the_observations():
    env = ExplorationEnv(**SMALL)
    a = env.possible_agents[0]
    assert env.observation_space(a) is env.observation_space(a)
    assert env.action_space(a) is env.action_space(a)
    obs, _ = env.reset(seed=1)
    for agent, o in obs.items():
        assert env.observation_space(agent).contains(o)
        assert o["action_mask"].ndim == 1 and o["action_mask"].dtype == np.int8


@pytest.mark.parametrize("strategy", ["rendezvous", "base"])
def test_many_steps_are_deterministic_for_a_seed_and_differ_across_seeds(strategy):
    def run(seed, policy_seed):
        env = ExplorationEnv(**SMALL, strategy=strategy, decision_interval=7, max_steps=400)
        rng = np.random.default_rng(policy_seed)
        steps = play(env, seed, lambda obs: random_masked(rng, env.agents, obs))
        return steps, env.record()

    (a, rec_a), (b, rec_b) = run(3, 0), run(3, 0)
    assert len(a) > 20  # many steps, not just the first (parallel_seed_test checks one)
    assert json.dumps(a) == json.dumps(b) and json.dumps(rec_a) == json.dumps(rec_b)
    c, _ = run(4, 0)
    assert json.dumps(a) != json.dumps(c)


def test_anomaly_env_is_deterministic_over_many_steps():
    def run(seed):
        env = AnomalyEnv(**SMALL_ANOMALY)
        rng = np.random.default_rng(0)
        return play(env, seed, lambda obs: random_masked(rng, env.agents, obs)), env.record()

    (a, ra), (b, rb) = run(5), run(5)
    assert len(a) == SMALL_ANOMALY["steps"] + 1
    assert json.dumps(a) == json.dumps(b) and json.dumps(ra) == json.dumps(rb)
    assert json.dumps(run(6)[0]) != json.dumps(a)


@pytest.mark.parametrize(
    "params",
    [
        dict(map="rugged", robots=5, strategy="rendezvous"),
        dict(map="random", size=(40, 40), robots=3, strategy="base", connection_time=100),
        dict(SMALL, strategy="rendezvous", faults=["lose:1@40", "dropout:0.2"]),
    ],
    ids=["rugged-rendezvous-5", "random-base-3", "faults"],
)
def test_scripted_nearest_frontier_through_the_env_reproduces_the_brains_record(params):
    seed = 7
    ref = exploration.run(exploration.Params(**params), seed)
    env = ExplorationEnv(**params)
    play(env, seed, lambda obs: nearest(env, obs))
    assert json.dumps(env.record()) == json.dumps(ref)


def test_keeping_the_plan_defers_to_the_brain_and_reproduces_its_record():
    ref = exploration.run(exploration.Params(**SMALL), 2)
    env = ExplorationEnv(**SMALL)
    play(env, 2, lambda obs: dict.fromkeys(env.agents, env.KEEP))
    assert json.dumps(env.record()) == json.dumps(ref)


def test_hooks_see_the_same_run_through_the_env_traces_included():
    seed = 1
    ref_trace = TraceWriter()
    exploration.run(exploration.Params(**SMALL), seed, hooks=[ref_trace])
    trace = TraceWriter()
    env = ExplorationEnv(**SMALL, hooks=[trace])
    play(env, seed, lambda obs: nearest(env, obs))
    assert trace.header == ref_trace.header
    ours, theirs = trace.arrays(), ref_trace.arrays()
    assert ours.keys() == theirs.keys()
    for key in ours:
        np.testing.assert_array_equal(ours[key], theirs[key], err_msg=key)


def test_an_anomaly_env_run_is_a_run_record_with_the_policys_moves():
    env = AnomalyEnv(**SMALL_ANOMALY)
    obs, _ = env.reset(seed=0)
    total = 0.0
    while env.agents:
        # always the first allowed move: the tracks show exactly those moves
        obs, rew, *_ = env.step(
            {a: int(np.flatnonzero(o["action_mask"])[0]) for a, o in obs.items()}
        )
        total += rew[env.possible_agents[0]] if rew else 0.0
    rec = env.record()
    assert rec["command"] == "anomaly" and rec["steps"] == SMALL_ANOMALY["steps"]
    ref = anomaly.run(anomaly.Params(**SMALL_ANOMALY), 0)
    assert rec["devils"] == ref["devils"] and rec["starts"] == ref["starts"]
    assert rec["tracks"] != ref["tracks"]  # the policy moved the rovers, not the gradient
    # the return telescopes: (map diagonal - final team error) / cell size
    final = rec["team_distance_error"][-1]
    diag = np.hypot(30, 30)
    assert total == pytest.approx(diag - (diag if final is None else final), abs=1e-6)


def test_bad_actions_raise_errors_naming_the_agent_and_the_action():
    env = ExplorationEnv(**SMALL, strategy="rendezvous")
    obs, _ = env.reset(seed=0)
    agent = env.agents[0]
    masked = int(np.flatnonzero(obs[agent]["action_mask"] == 0)[0])
    with pytest.raises(ActionError, match=rf"action {masked} .*'{agent}'.*masked out"):
        env.step({agent: masked})
    with pytest.raises(ActionError, match=r"action 0 for agent 'rover_9'.*not in agents"):
        env.step({"rover_9": 0})
    with pytest.raises(ActionError, match=rf"action 99 for agent '{agent}' is outside"):
        env.step({agent: 99})
    with pytest.raises(ActionError, match=rf"'north' for agent '{agent}' is not an integer"):
        env.step({agent: "north"})
    aenv = AnomalyEnv(**SMALL_ANOMALY)
    obs, _ = aenv.reset(seed=0)
    agent = aenv.agents[0]
    bad = np.flatnonzero(obs[agent]["action_mask"] == 0)
    if bad.size:
        with pytest.raises(ActionError, match=rf"action {bad[0]} \(move .*'{agent}'"):
            aenv.step({agent: int(bad[0])})


def test_a_lost_rover_leaves_agents_and_may_not_act_again():
    env = ExplorationEnv(**SMALL, faults=["lose:1@10"])
    obs, _ = env.reset(seed=0)
    while "rover_1" in env.agents:
        obs, _rew, term, _trunc, _ = env.step(nearest(env, obs))
    assert term["rover_1"] and env.agents
    with pytest.raises(ActionError, match=r"agent 'rover_1', which is not in agents"):
        env.step({"rover_1": env.KEEP})


def test_render_gives_the_top_view_as_rgb():
    env = ExplorationEnv(**SMALL, render_mode="rgb_array", render_size=(320, 240))
    obs, _ = env.reset(seed=0)
    env.step(nearest(env, obs))
    frame = env.render()
    assert frame.shape == (240, 320, 3) and frame.dtype == np.uint8 and frame.std() > 0
    aenv = AnomalyEnv(**SMALL_ANOMALY, render_mode="rgb_array", render_size=(320, 240))
    aenv.reset(seed=0)
    assert aenv.render().shape == (240, 320, 3)


@pytest.mark.parametrize(
    "kw",
    [
        dict(mission="exploration", map="random", size=(16, 16)),
        dict(mission="anomaly", width=20, height=20, devil_margin=4.0, steps=10),
    ],
)
def test_the_single_rover_gymnasium_wrapper_passes_gymnasiums_checks(kw):
    # check_env() steps with unmasked random actions, which the env rejects (as it must):
    # run its reset checks, and its passive step checker on masked actions
    env = SingleRoverEnv(**kw)
    checker.check_observation_space(env.observation_space)
    checker.check_action_space(env.action_space)
    checker.check_reset_return_type(env)
    checker.check_reset_seed_determinism(env)
    checker.check_reset_options(env)
    checker.check_reset_return_info_deprecation(env)
    checker.env_reset_passive_checker(env, seed=0)
    obs, _ = env.reset(seed=0)
    done, steps = False, 0
    while not done:
        a = int(np.flatnonzero(obs["action_mask"])[-1])
        obs, _r, term, trunc, _ = checker.env_step_passive_checker(env, a)
        assert env.observation_space.contains(obs)
        done, steps = term or trunc, steps + 1
    assert env.record()["steps"] >= 1


def test_params_are_keyword_arguments_and_checked():
    with pytest.raises(ValueError, match="robots"):
        ExplorationEnv(robots=0)
    with pytest.raises(ValueError, match="nonsense"):
        AnomalyEnv(nonsense=1)
    with pytest.raises(ValueError, match="one rover, got robots=2"):
        SingleRoverEnv(robots=2)


@pytest.mark.parametrize("seed", [True, "7", 2.9, -1, 2**63])
def test_reset_takes_seeds_by_the_one_seed_rule(seed):
    env = ExplorationEnv(**SMALL)
    with pytest.raises(ValueError, match="seed"):
        env.reset(seed=seed)
    obs, _ = env.reset(seed=np.int64(3))  # numpy integers are integers
    assert env._seed == 3 and type(env._seed) is int and obs


@pytest.mark.parametrize(
    "kwargs, name",
    [({"targets": 2.5}, "targets"), ({"targets": True}, "targets"),
     ({"view_radius": True}, "view_radius"), ({"spread": 0}, "spread"),
     ({"decision_interval": 1.5}, "decision_interval"), ({"reward_cells": float("nan")},
     "reward_cells"), ({"move_cost": float("inf")}, "move_cost"), ({"reward_data": "1"},
     "reward_data"), ({"hooks": [1]}, "hooks"), ({"hooks": None}, "hooks"),
     ({"render_size": (0, 0)}, "render_size"), ({"render_size": 640}, "render_size"),
     ({"render_size": (640.5, 480)}, "render_size"), ({"view_radius": 10**9}, "view_radius")],
)  # fmt: skip
def test_env_arguments_are_checked_at_the_boundary(kwargs, name):
    with pytest.raises(ValueError, match=name):
        ExplorationEnv(**SMALL, **kwargs)


@pytest.mark.parametrize(
    "kwargs, name",
    [({"readings": 1.0}, "readings"), ({"scale": float("nan")}, "scale"),
     ({"hooks": [object()]}, "hooks"), ({"render_size": (8, 8)}, "render_size")],
)  # fmt: skip
def test_anomaly_env_arguments_are_checked_at_the_boundary(kwargs, name):
    with pytest.raises(ValueError, match=name):
        AnomalyEnv(**SMALL_ANOMALY, **kwargs)


def test_non_integer_actions_and_steps_are_refused():
    env = ExplorationEnv(**SMALL)
    env.reset(seed=0)
    agent = env.agents[0]
    for bad in (float(env.KEEP), True, np.float64(env.KEEP)):
        with pytest.raises(ActionError, match="is not an integer"):
            env.step({agent: bad})
    with pytest.raises(ActionError, match="dict of agent -> action"):
        env.step([env.KEEP, env.KEEP])
    env.step({agent: np.int64(env.KEEP)})  # numpy integers, and 0-d arrays, are actions
    env.step({agent: np.array(env.KEEP)})
