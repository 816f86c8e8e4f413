"""The learning environments on the physics body: the same API suites on PyBullet rovers
(tiny maps, few ticks: a physics tick is ~100 control periods)."""

from __future__ import annotations

import json

import numpy as np
import pytest
from pettingzoo.test import parallel_api_test

from marsbullet.core.seeding import Streams
from marsbullet.envs import AnomalyEnv, ExplorationEnv
from marsbullet.terrain.maps import generate_rugged, save_npz

pytest.importorskip("pybullet")


@pytest.fixture(scope="module")
def small_map(tmp_path_factory):
    path = tmp_path_factory.mktemp("maps") / "small.npz"
    save_npz(generate_rugged(Streams(3), 12, 12), path)
    return str(path)


@pytest.fixture(scope="module")
def flat30(tmp_path_factory):
    path = tmp_path_factory.mktemp("maps") / "flat30.npy"
    np.save(path, np.ones((30, 30), dtype=np.int64))
    return str(path)


def _explore(small_map, **kw):
    return ExplorationEnv(
        map=small_map, robots=2, strategy="base", connection_time=30, body="physics", **kw
    )


def test_parallel_api_test_passes_on_the_physics_exploration_body(small_map):
    parallel_api_test(_explore(small_map, max_steps=12), num_cycles=12)


def test_parallel_api_test_passes_on_the_physics_anomaly_body(flat30):
    env = AnomalyEnv(
        robots=2, width=30, height=30, devil_margin=5.0, steps=3, body="physics", map=flat30
    )
    parallel_api_test(env, num_cycles=5)


def test_physics_env_runs_are_deterministic_and_give_physics_records(small_map):
    def run():
        env = _explore(small_map, max_steps=20, decision_interval=4)
        rng = np.random.default_rng(0)
        obs, _ = env.reset(seed=1)
        rewards = []
        while env.agents:
            acts = {a: int(rng.choice(np.flatnonzero(obs[a]["action_mask"]))) for a in env.agents}
            obs, rew, *_ = env.step(acts)
            rewards.append(rew)
        rec = env.record()
        env.close()
        rec.pop("timing")
        return rewards, rec

    (ra, a), (rb, b) = run(), run()
    assert a["sim_time"] > 0 and a["moves"] > 0  # PyBullet rovers drove
    assert json.dumps(ra) == json.dumps(rb) and json.dumps(a) == json.dumps(b)
