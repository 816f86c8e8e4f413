"""The library-free policies and the explore-policy run command (the learning example's)."""

from __future__ import annotations

import json

import pytest

from marsbullet.core.errors import InputError
from marsbullet.envs import policies
from marsbullet.missions import exploration

SMALL = dict(map="random", size=(16, 16), robots=3, connection_time=30)


def _without(rec: dict, *keys: str) -> dict:
    return {k: v for k, v in rec.items() if k not in keys}


def test_the_nearest_policy_run_is_the_brains_run():
    ref = exploration.run(exploration.Params(**SMALL), 3)
    rec = policies.run(policies.Params(**SMALL, policy="nearest"), 3)
    assert rec["command"] == "explore-policy" and rec["params"]["policy"] == "nearest"
    same = ("command", "params", "policy", "env_return")
    assert json.dumps(_without(rec, *same)) == json.dumps(_without(ref, *same))


def test_the_linear_policys_start_weights_are_the_nearest_frontier_brain(tmp_path):
    x0 = (-1.0, 0.0, 0.0, 0.0, -1.0, 0.0, 0.0, 0.0)
    path = tmp_path / "policy.json"
    path.write_text(json.dumps({"policy": policies.LinearPolicy(x0).to_json()}))
    a = policies.run(policies.Params(**SMALL, policy=str(path)), 4)
    b = policies.run(policies.Params(**SMALL, policy="nearest"), 4)
    assert _without(a, "params", "policy") == _without(b, "params", "policy")
    assert policies.LinearPolicy.load(path).weights.tolist() == list(x0)


def test_the_random_policy_is_reproducible_and_worse_than_the_brain():
    p = policies.Params(**SMALL, policy="random", policy_seed=1)
    a, b = policies.run(p, 5), policies.run(p, 5)
    assert json.dumps(a) == json.dumps(b)
    brain = policies.run(policies.Params(**SMALL), 5)
    assert a["env_return"] < brain["env_return"]


def test_a_bad_policy_names_the_field(tmp_path):
    with pytest.raises(InputError, match="policy"):
        policies.check(policies.Params(**SMALL, policy=str(tmp_path / "missing.json")))
    with pytest.raises(ValueError, match="8 finite weights"):
        policies.LinearPolicy([1.0, 2.0])
