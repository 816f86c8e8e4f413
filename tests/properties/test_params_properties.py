"""Property tests (Hypothesis) of the input contract: a value inside a parameter's documented
range is accepted, one outside it (or NaN, infinite, a bool, a string) is refused by one error
naming that parameter. Over every bounded number of the run commands' ``Params``, the seed rule
and the learning environments' arguments; few examples each, so the suite stays fast."""

from __future__ import annotations

import math

import annotated_types as at
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from marsbullet.core.config import validate
from marsbullet.core.errors import InputError
from marsbullet.core.seeding import MAX_SEED, check_seed
from marsbullet.missions import anomaly, exploration

FAST = settings(max_examples=25, deadline=None, suppress_health_check=[HealthCheck.too_slow])
#: What a field needs beside it to be meaningful (the rule refusing options that change nothing).
CONTEXT = {
    ("exploration", "data_unit"): {"exchange": "timed", "radio": "uhf"},
    ("anomaly", "reform_downwind"): {"strategy": "array", "estimator": "passes"},
}
#: Fields whose valid range also depends on other fields (checked in test_bad_input's table).
COUPLED = {("anomaly", "devil_margin"), ("anomaly", "start_radius")}
LARGE = 1e6  # an upper end for fields documented as unbounded above


def _bounds(info) -> tuple[float | None, bool, float | None, bool]:
    lo = hi = None
    lo_open = hi_open = False
    for m in info.metadata:
        if isinstance(m, at.Ge):
            lo = m.ge
        elif isinstance(m, at.Gt):
            lo, lo_open = m.gt, True
        elif isinstance(m, at.Le):
            hi = m.le
        elif isinstance(m, at.Lt):
            hi, hi_open = m.lt, True
    return lo, lo_open, hi, hi_open


FIELDS = [
    (module, name, info)
    for module in (exploration, anomaly)
    for name, info in module.Params.model_fields.items()
    if info.annotation in (int, float) and (module.__name__.rsplit(".", 1)[1], name) not in COUPLED
]
IDS = [f"{m.__name__.rsplit('.', 1)[1]}.{n}" for m, n, _ in FIELDS]


def _number_text(text: str) -> bool:
    """A string a number field takes as that number (sweep files: ``"40"``), or blank."""
    try:
        float(text)
    except ValueError:
        return text.strip() == ""
    return True


def _context(module, name: str) -> dict:
    return CONTEXT.get((module.__name__.rsplit(".", 1)[1], name), {})


@pytest.mark.parametrize("module, name, info", FIELDS, ids=IDS)
@FAST
@given(data=st.data())
def test_inside_the_range_is_accepted(module, name, info, data):
    lo, lo_open, hi, hi_open = _bounds(info)
    top = hi if hi is not None else (lo or 0) + LARGE
    if info.annotation is int:
        value = data.draw(st.integers(int(lo) + lo_open, int(top) - hi_open))
    else:
        value = data.draw(
            st.floats(lo, top, exclude_min=lo_open, exclude_max=hi_open or hi is None)
        )
    params = validate(module.Params, {**_context(module, name), name: value})
    assert getattr(params, name) == value


@pytest.mark.parametrize("module, name, info", FIELDS, ids=IDS)
@FAST
@given(data=st.data())
def test_outside_the_range_is_one_named_error(module, name, info, data):
    lo, lo_open, hi, hi_open = _bounds(info)
    bad = [st.just(math.nan), st.just(math.inf), st.just(-math.inf), st.booleans(),
           st.text(min_size=1, max_size=5).filter(lambda s: not _number_text(s))]  # fmt: skip
    if lo is not None:
        below = lo if lo_open else lo - (1 if info.annotation is int else 1e-9 * max(1, abs(lo)))
        bad.append(st.floats(max_value=below, allow_nan=False, allow_infinity=False, width=64))
    if hi is not None:
        above = hi if hi_open else hi + (1 if info.annotation is int else 1e-9 * max(1, abs(hi)))
        bad.append(st.floats(min_value=above, allow_nan=False, allow_infinity=False))
    if info.annotation is int:
        bad.append(st.floats(allow_nan=False, allow_infinity=False).filter(lambda x: x % 1))
    value = data.draw(st.one_of(bad))
    if info.annotation is int and isinstance(value, float) and value.is_integer():
        value = value + 0.5  # a float that is a whole number is taken as that number
    with pytest.raises(InputError) as err:
        validate(module.Params, {**_context(module, name), name: value})
    assert err.value.field == name


@FAST
@given(st.integers(0, 40), st.sampled_from(["base", "rendezvous"]), st.integers(1, 4))
def test_a_small_run_inside_the_ranges_runs(seed, strategy, robots):
    # few examples: each a whole (small) run
    params = exploration.Params(map="random", size=(10, 10), strategy=strategy, robots=robots)
    record = exploration.run(params, seed)
    assert record["seed"] == seed and record["termination"] in ("completed", "max_steps")


@FAST
@given(st.one_of(st.integers(), st.floats(), st.booleans(), st.text(max_size=3), st.none()))
def test_the_seed_rule(seed):
    ok = isinstance(seed, int) and not isinstance(seed, bool) and 0 <= seed <= MAX_SEED
    if ok:
        assert check_seed(seed) == seed
    else:
        with pytest.raises(InputError, match="seed"):
            check_seed(seed)


ENV_INTS = {"targets": (1, 64), "view_radius": (1, 24), "spread": (1, 24)}


@pytest.mark.parametrize("name", sorted(ENV_INTS))
@settings(max_examples=12, deadline=None)
@given(value=st.one_of(st.integers(-5, 100), st.floats(allow_nan=True), st.booleans()))
def test_env_integer_arguments(name, value):
    pytest.importorskip("pettingzoo")
    from marsbullet.envs import ExplorationEnv

    lo, hi = ENV_INTS[name]
    small = dict(map="random", size=(24, 24), robots=2)
    if isinstance(value, int) and not isinstance(value, bool) and lo <= value <= hi:
        env = ExplorationEnv(**small, **{name: value})
        assert getattr(env, {"targets": "n_targets"}.get(name, name)) == value
    else:
        with pytest.raises(ValueError, match=name):
            ExplorationEnv(**small, **{name: value})


@settings(max_examples=12, deadline=None)
@given(value=st.one_of(st.floats(allow_nan=True, allow_infinity=True), st.booleans()))
def test_env_reward_arguments(value):
    pytest.importorskip("pettingzoo")
    from marsbullet.envs import ExplorationEnv

    small = dict(map="random", size=(24, 24), robots=2)
    if isinstance(value, float) and math.isfinite(value):
        assert ExplorationEnv(**small, move_cost=value).weights[2] == value
    else:
        with pytest.raises(ValueError, match="move_cost"):
            ExplorationEnv(**small, move_cost=value)
